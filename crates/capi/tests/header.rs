//! include/adaptarm.h is what cbindgen makes of this crate now: a change of the interface that
//! did not regenerate the header fails here (and so in CI). `ADAPTARM_BLESS_HEADER=1` writes it.

use std::path::PathBuf;

#[test]
fn the_checked_in_header_is_up_to_date() {
    let crate_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new().with_crate(&crate_dir).with_config(config).generate().expect("cbindgen generates the header");
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).expect("UTF-8 header");
    let path = crate_dir.join("../../include/adaptarm.h");
    if std::env::var_os("ADAPTARM_BLESS_HEADER").is_some() {
        std::fs::write(&path, &generated).expect("write include/adaptarm.h");
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    if checked_in != generated {
        let first = checked_in.lines().zip(generated.lines()).position(|(a, b)| a != b).unwrap_or(checked_in.lines().count().min(generated.lines().count()));
        panic!(
            "include/adaptarm.h differs from what cbindgen generates (first at line {}):\n  checked in: {:?}\n  generated:  {:?}\nregenerate it: ADAPTARM_BLESS_HEADER=1 cargo test -p adaptarm-capi --test header",
            first + 1,
            checked_in.lines().nth(first).unwrap_or("<end>"),
            generated.lines().nth(first).unwrap_or("<end>")
        );
    }
}
