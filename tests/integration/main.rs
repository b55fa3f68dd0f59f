//! talus's integration tests, one file per concern, built as one test binary: the crates they
//! would be apart compile and link the same library code two dozen times over.
//! `cargo test --release --test integration NAME::` runs one file's tests (`corpus::`,
//! `statics_campaign::`…). tests/job_campaign.rs stands apart (see there why).

mod support;

mod anatomy;
mod api_errors;
mod atlas_errors;
mod certification;
mod cli;
mod corpus;
mod cross_check;
mod every_model;
mod figures;
mod identify;
mod jobs;
mod layers;
mod mutations;
mod osim;
mod outputs;
mod pipeline;
mod reference_strain;
mod schema;
mod sensitivity;
mod shards;
mod sim3;
mod solver_driver;
mod spatial;
mod spatial_campaign;
mod statics;
mod statics_campaign;
mod studies;
