//! Exports only the FMI functions from the FMU binary: a dependency's `#[no_mangle]`
//! helper (fmi-sys's `callback_log`) would otherwise be exported too. One list,
//! `src/fmi/exports.map` (a GNU ld version script), serves every platform:
//! - Linux: the version script itself;
//! - Windows (mingw): a module-definition file written from its global names (GNU ld
//!   for PE ignores version scripts);
//! - macOS: an exported-symbols list of the same names (ld64 has no version scripts),
//!   cross-linked on Linux by scripts/linkers/darwin-ld64 or natively on a Mac.

use std::path::PathBuf;
use std::{env, fs};

const MAP: &str = "src/fmi/exports.map";

/// The names under `global:` in the version script.
fn global_names(map: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut in_global = false;
    for line in map.lines().map(str::trim) {
        if line.starts_with("global:") {
            in_global = true;
        } else if line.starts_with("local:") {
            in_global = false;
        } else if in_global && let Some(name) = line.strip_suffix(';') {
            names.push(name.trim().to_owned());
        }
    }
    names
}

fn main() {
    println!("cargo:rerun-if-changed={MAP}");
    let map = fs::read_to_string(MAP).expect("src/fmi/exports.map");
    let names = global_names(&map);
    assert!(
        !names.is_empty()
            && names
                .iter()
                .all(|n| (n.starts_with("fmi2") || n.starts_with("fmi3")) && !n.contains('*')),
        "{MAP}: expected explicit fmi2 and fmi3 names under global:"
    );
    let out = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR"));
    match env::var("CARGO_CFG_TARGET_OS").as_deref() {
        Ok("windows") => {
            let def = out.join("QzsIsolator.def");
            let mut text = String::from("EXPORTS\n");
            for n in &names {
                text.push_str(&format!("    {n}\n"));
            }
            fs::write(&def, text).expect("write .def");
            println!("cargo:rustc-cdylib-link-arg={}", def.display());
            // Same sources, same bytes: no link time in the PE headers, and no COFF
            // symbol table (it would name the random temporary directories in which
            // rustc makes the import libraries of std's raw-dylib imports).
            println!("cargo:rustc-cdylib-link-arg=-Wl,--no-insert-timestamp");
            println!("cargo:rustc-cdylib-link-arg=-Wl,--strip-all");
        }
        Ok("macos") => {
            let list = out.join("exported_symbols.txt");
            let text: String = names.iter().map(|n| format!("_{n}\n")).collect();
            fs::write(&list, text).expect("write exported symbols list");
            println!(
                "cargo:rustc-cdylib-link-arg=-Wl,-exported_symbols_list,{}",
                list.display()
            );
            // The dylib's own name (LC_ID_DYLIB), which a loader records: by default the
            // absolute path of target/.../deps/libqzs_isolator.dylib on the builder,
            // which is neither where an importer puts it nor the same on two builders.
            println!("cargo:rustc-cdylib-link-arg=-Wl,-install_name,@rpath/QzsIsolator.dylib");
        }
        _ => println!("cargo:rustc-cdylib-link-arg=-Wl,--version-script={MAP}"),
    }
}
