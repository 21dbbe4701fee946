#!/bin/sh
# Prints the GMM tests' fingerprints (k-means labels, EM fits) of the
# checked-out version as the Rust arrays `RECORDED` and `FITS_FUSED` (on a
# CPU with FMA) or `FITS` (without, and with the portable kernels: the second
# run below) in core/src/gmm/mod.rs: run it on the version whose results are the reference
# (the tests then hold every later version to them, bit for bit). The
# wasm32 arrays (libm's ln may differ in the last bit) are the left side of
# the same asserts when `cargo test -p lfd-core --lib --target
# wasm32-unknown-unknown gmm::tests` fails on a new reference.
set -eu
cd "$(dirname "$0")/../.."
for features in "" portable-kernels; do
  LFD_PRINT_FINGERPRINTS=1 cargo test -q -p lfd-core --features "$features" --lib -- --nocapture --exact gmm::tests::kmeans_labels_are_those_of_the_unfused_kernels gmm::tests::em_fits_are_as_recorded --test-threads 1 2>/dev/null |
    sed -n '/^const /,/^];/p'
done
