//! The studio's integration tests in one test binary: each file below is a
//! module. One binary links egui, wgpu and the studio once instead of
//! thirteen times (the link is most of a debug test build on 2 cores).
//! `cargo test -p lfd-studio --test app -- snapshots::` runs one module.

mod arm;
mod bounds;
mod bridge;
mod canvas_layers;
mod characters;
mod ds_views;
mod file_dialog;
mod fuzz;
mod interaction;
mod jobs;
mod lasa;
mod navigation;
mod policies;
mod recordings;
mod robustness;
mod scale;
mod share;
mod snapshots;
mod support;
mod warm_up;
