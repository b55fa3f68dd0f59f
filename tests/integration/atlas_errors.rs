//! Every malformed atlas gives an error that names the file, the entry, the field and the value.

use std::path::Path;

use talus::geometry::atlas::Atlas;

fn bundled_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("atlas_geometry/borucka2019.toml")).unwrap()
}

/// Loads the bundled atlas with one textual edit and returns the error message.
fn error_after(from: &str, to: &str) -> String {
    let text = bundled_text();
    assert!(text.contains(from), "edit anchor {from:?} not in the atlas");
    let edited = text.replacen(from, to, 1);
    match Atlas::from_toml_str(&edited, Path::new("subject7.toml")) {
        Ok(_) => panic!("edit {from:?} -> {to:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    assert!(msg.starts_with("subject7.toml"), "{msg}");
    for p in parts {
        assert!(msg.contains(p), "{p:?} not in: {msg}");
    }
}

#[test]
fn the_bundled_atlas_loads() {
    let a = Atlas::from_toml_str(&bundled_text(), Path::new("bundled")).unwrap();
    assert_eq!((a.ligaments.len(), a.contacts.len()), (6, 2));
    let back = Atlas::from_toml_str(&a.to_toml_string(), Path::new("round-trip")).unwrap();
    assert_eq!(a, back);
}

#[test]
fn not_toml() {
    assert_names(&error_after("[meta]", "[meta"), &["malformed atlas TOML"]);
}

#[test]
fn missing_and_unknown_fields() {
    assert_names(
        &error_after("B = 34.62\nsource = \"Di Gregorio et al. 2007 (TiCaL)", "source = \"x"),
        &["missing field `B`"],
    );
    assert_names(
        &error_after("tcs_radius = 18.94\nE = 10.0", "tcs_radius = 18.94\nE = 10.0\nEE = 3"),
        &["unknown field `EE`"],
    );
    assert_names(&error_after("tfs = [13.14, 2.00, -24.0]", "tfs = [13.14, 2.00]"), &["tfs"]);
}

#[test]
fn non_finite_numbers() {
    assert_names(
        &error_after("tcs = [24.99, 0.29, -17.0]", "tcs = [24.99, nan, -17.0]"),
        &["ligament \"ATT\"", "`tcs[1]` = NaN", "finite"],
    );
    assert_names(&error_after("tfs_radius = 23.05", "tfs_radius = inf"), &["contact \"medial\"", "`tfs_radius` = inf"]);
}

#[test]
fn duplicate_and_bad_names() {
    assert_names(&error_after("name = \"TC\"", "name = \"ATT\""), &["ligament[1]", "`name` = \"ATT\"", "unique"]);
    assert_names(&error_after("name = \"lateral\"", "name = \"PTF\""), &["contact[1]", "unique"]);
    assert_names(&error_after("name = \"CF\"", "name = \"C.F\""), &["`name` = \"C.F\""]);
}

#[test]
fn impossible_contact_geometry_and_material() {
    assert_names(
        &error_after("tfs_radius = 23.05", "tfs_radius = 18.0"),
        &["contact \"medial\"", "`tfs_radius` = 18", "r_a > r_b"],
    );
    assert_names(&error_after("tcs_radius = 18.94", "tcs_radius = -1.0"), &["`tcs_radius` = -1"]);
    assert_names(&error_after("E = 10.0", "E = 0.0"), &["`E` = 0", "MPa"]);
    assert_names(&error_after("nu = 0.46", "nu = 0.5"), &["`nu` = 0.5"]);
    assert_names(
        &error_after("tcs_center = [4.40, -5.00, -9.5]", "tcs_center = [4.40, -4.00, -9.5]"),
        &["penetrate", "tcs_center"],
    );
}

#[test]
fn degenerate_ligaments_and_stiffness() {
    assert_names(
        &error_after("tcs = [24.99, 0.29, -17.0]", "tcs = [13.14, 2.00, -24.0]"),
        &["ligament \"ATT\"", "3D slack length"],
    );
    assert_names(
        &error_after("tcs = [24.99, 0.29, -17.0]", "tcs = [13.14, 2.00, -17.0]"),
        &["ligament \"ATT\"", "planar slack length"],
    );
    assert_names(&error_after("A = 0.2868\nB", "A = -0.2868\nB"), &["`A` = -0.2868"]);
    assert_names(&error_after("B = 34.62\n", "B = 0\n"), &["`B` = 0"]);
}

#[test]
fn no_ligaments() {
    let text = bundled_text();
    let cut = text.find("[[ligament]]").unwrap();
    let contacts = text.find("[[contact]]").unwrap();
    let edited = format!("{}{}", &text[..cut], &text[contacts..]);
    let msg = Atlas::from_toml_str(&edited, Path::new("subject7.toml")).unwrap_err().to_string();
    assert!(msg.contains("ligament"), "{msg}");
}
