#!/bin/sh
# Prints the GMM tests' fingerprints (k-means labels, EM fits) of the
# checked-out version as the Rust arrays `RECORDED` and `FITS` in
# core/src/gmm/mod.rs: run it on the version whose results are the reference
# (the tests then hold every later version to them, bit for bit). The
# wasm32 arrays (libm's ln may differ in the last bit) are the left side of
# the same asserts when `cargo test -p lfd-core --lib --target
# wasm32-unknown-unknown gmm::tests` fails on a new reference.
set -eu
cd "$(dirname "$0")/../.."
LFD_PRINT_FINGERPRINTS=1 cargo test -q -p lfd-core --lib -- --nocapture --exact gmm::tests::kmeans_labels_are_those_of_the_unfused_kernels gmm::tests::em_fits_are_those_of_the_unfused_kernels --test-threads 1 2>/dev/null |
  sed -n '/^const /,/^];/p'
