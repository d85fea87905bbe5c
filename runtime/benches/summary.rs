//! The table of `robodraw robot bench` without the CLI: best-of-5 ns per call
//! of every algorithm next to the Pinocchio 4.1 reference.
//! Run: `cargo bench -p robodraw-runtime --bench summary`.

use robodraw_runtime::RobotModel;
use robodraw_runtime::bench::{BenchConfig, measure};

fn main() {
    // cargo bench passes `--bench`; nothing to parse
    let model = RobotModel::iiwa14();
    println!(
        "{:<10} {:>10} {:>14} {:>7}",
        "algorithm", "ns/call", "Pinocchio ns", "ratio"
    );
    for r in measure(&model, &BenchConfig::default()) {
        println!(
            "{:<10} {:>10.1} {:>14.0} {:>7.2}",
            r.name,
            r.ns_per_call,
            r.reference_ns,
            r.ns_per_call / r.reference_ns
        );
    }
}
