//! Exports only the FMI functions from the FMU binary: a dependency's `#[no_mangle]`
//! helper (fmi-sys's `callback_log`) would otherwise be exported too.

fn main() {
    println!("cargo:rerun-if-changed=src/fmi/exports.map");
    println!("cargo:rustc-cdylib-link-arg=-Wl,--version-script=src/fmi/exports.map");
}
