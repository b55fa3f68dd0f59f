//! fitted.json of schema version 1 (before the keys took the CSV's column names) still loads,
//! with the same fits as the version 2 file the same run writes now.

use std::path::Path;

use talus::FittedModel;

#[test]
fn a_schema_1_fitted_model_reads_as_the_schema_2_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let old = FittedModel::from_file(&root.join("tests/data/fitted_schema1.json")).unwrap();
    let new = FittedModel::from_file(&root.join("results/paper/fitted.json")).unwrap();
    assert_eq!((old.schema_version, new.schema_version), (1, 2));
    assert_eq!(old.atlas, new.atlas);
    for (o, n) in old.ligaments.iter().zip(&new.ligaments) {
        assert_eq!(
            (o.a, o.b, o.std_error_a, o.std_error_b, o.correlation_ab, o.start_a, o.start_b),
            (n.a, n.b, n.std_error_a, n.std_error_b, n.correlation_ab, n.start_a, n.start_b),
            "{}",
            o.name
        );
    }
    let text = std::fs::read_to_string(root.join("results/paper/fitted.json")).unwrap();
    for key in
        ["\"A_n\"", "\"A_se_n\"", "\"B_se\"", "\"corr_AB\"", "\"start_A_n\"", "\"start_B\"", "\"aicc\"", "\"dof\""]
    {
        assert!(text.contains(key), "{key}");
    }
}
