//! Sets the cfg `rpp_avx512` when the compiler has the AVX-512 intrinsics and target features
//! (stable since Rust 1.89, newer than the crate's minimum), so the AVX-512 kernel of the Dyna-Q
//! RNG is built only then; older compilers build the AVX2 kernel alone, with the same results.

use std::process::Command;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(rpp_avx512)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=RUSTC");
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let version = Command::new(rustc).arg("--version").output().ok().and_then(|o| String::from_utf8(o.stdout).ok());
    if version.as_deref().and_then(minor_version).is_some_and(|minor| minor >= 89) {
        println!("cargo::rustc-cfg=rpp_avx512");
    }
}

/// The minor version of a Rust 1.x compiler from its `--version` line ("rustc 1.95.0 (...)").
fn minor_version(line: &str) -> Option<u32> {
    let mut parts = line.split_whitespace().nth(1)?.split('.');
    (parts.next()? == "1").then_some(())?;
    parts.next()?.parse().ok()
}
