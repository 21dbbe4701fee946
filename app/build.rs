//! The character layouts are fetched at build time (hanzi-writer-data, never
//! committed): a plain `cargo build` of a fresh clone runs the same script
//! the README's commands run.

use std::path::PathBuf;
use std::process::Command;

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default());
    let layouts = manifest.join("../assets/layouts/layouts.json");
    println!("cargo:rerun-if-changed=../assets/layouts/layouts.json");
    println!("cargo:rerun-if-changed=../assets/layouts/characters.txt");
    if layouts.exists() {
        return;
    }
    let fetched = Command::new("bash")
        .arg(manifest.join("../assets/layouts/fetch.sh"))
        .status()
        .is_ok_and(|s| s.success());
    if !fetched {
        println!(
            "cargo:warning=assets/layouts/layouts.json is missing and assets/layouts/fetch.sh \
             could not fetch it (it needs npm and python3): run it by hand"
        );
    }
}
