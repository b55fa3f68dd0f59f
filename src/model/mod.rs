//! The elements of the planar model: ligament laws, cables and Hertzian contact pairs.

pub mod cable;
pub mod contact;
pub mod law;
pub mod span;
pub mod tangent;
