//! A bounded pass of the mutation fuzzer (`lfd_studio::fuzz`): mutated
//! session files, CSVs and the whole chain they drive. The long run is
//! `cargo run --release -p lfd-studio --example fuzz -- CASES [SEED]`.

#[test]
fn a_bounded_fuzz_pass_is_clean() {
    // Debug build on 2 cores: ~4 000 cases in well under 60 s, a tenth of
    // the loaded sessions through every view and the arm.
    let report = lfd_studio::fuzz::run(4000, 2026, 10);
    println!("{report:?}");
    assert!(report.failures.is_empty(), "{:#?}", report.failures);
    // The pass exercised both sides: refusals and sessions that load.
    assert!(
        report.loaded > 100 && report.loaded < report.cases,
        "{report:?}"
    );
    assert!(report.chained > 10, "{report:?}");
}
