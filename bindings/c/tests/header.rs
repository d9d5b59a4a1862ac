//! include/tendon_device.h is what cbindgen makes of src/ with cbindgen.toml.
//! A change of the ABI without the header (or the other way round) fails
//! here; `TENDON_BLESS=1 cargo test -p tendon-device-c --test header`
//! rewrites the committed header.

use std::path::Path;

#[test]
fn the_committed_header_is_the_generated_one() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config =
        cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut generated);
    let generated = String::from_utf8(generated).expect("UTF-8 header");
    let path = crate_dir.join("include/tendon_device.h");
    if std::env::var_os("TENDON_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("write the header");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} differs from what cbindgen generates; run \
         `TENDON_BLESS=1 cargo test -p tendon-device-c --test header` and commit it",
        path.display()
    );
}
