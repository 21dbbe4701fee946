//! The core tests of the vectorised kernels (DTW, DMP, GMM), built only with
//! the `portable-kernels` feature (`required-features`): `tests/run-all.sh` runs them again with
//! the kernels' any-x86-64 (SSE2) versions, which a machine with AVX-512
//! never runs otherwise. The same files as in `core/tests/core/`.

#[path = "core/dmp.rs"]
mod dmp;
#[path = "core/dtw.rs"]
mod dtw;
#[path = "core/gmm.rs"]
mod gmm;
