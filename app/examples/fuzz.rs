//! The long fuzz run: `cargo run --release -p lfd-studio --example fuzz --
//! CASES [SEED] [CHAIN_EVERY]` (defaults 1 000 000, 1, 50). Prints the
//! report; exits 1 when any case failed.

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let cases = args.first().copied().unwrap_or(1_000_000) as usize;
    let seed = args.get(1).copied().unwrap_or(1);
    let chain_every = args.get(2).copied().unwrap_or(50) as usize;
    let started = std::time::Instant::now();
    let report = lfd_studio::fuzz::run(cases, seed, chain_every);
    println!(
        "{} cases in {:.0} s: {} sessions loaded, {} through the whole chain, {} CSVs imported, \
         slowest case {:.3} s, {} failures",
        report.cases,
        started.elapsed().as_secs_f64(),
        report.loaded,
        report.chained,
        report.csv_imported,
        report.slowest_s,
        report.failures.len()
    );
    for f in report.failures.iter().take(50) {
        println!("  {f}");
    }
    if !report.failures.is_empty() {
        std::process::exit(1);
    }
}
