//! With the `sdp` feature, link BLAS and LAPACK for Clarabel from the system OpenBLAS (Debian's
//! libopenblas-dev: one shared library with both). `SESYNC_BLAS_LIBS` overrides the library names
//! (comma-separated, e.g. `blas,lapack` for the reference implementations) and
//! `SESYNC_BLAS_LIB_DIR` adds a search directory.

fn main() {
    println!("cargo:rerun-if-env-changed=SESYNC_BLAS_LIBS");
    println!("cargo:rerun-if-env-changed=SESYNC_BLAS_LIB_DIR");
    if std::env::var_os("CARGO_FEATURE_SDP").is_none() {
        return;
    }
    if let Ok(dir) = std::env::var("SESYNC_BLAS_LIB_DIR") {
        println!("cargo:rustc-link-search=native={dir}");
    }
    let libs = std::env::var("SESYNC_BLAS_LIBS").unwrap_or_else(|_| "openblas".into());
    for lib in libs.split(',').map(str::trim).filter(|l| !l.is_empty()) {
        println!("cargo:rustc-link-lib=dylib={lib}");
    }
}
