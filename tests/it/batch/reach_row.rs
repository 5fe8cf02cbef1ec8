//! A Reach (`=`) stop condition on a series column that the runner evaluates only at records
//! (`coord_star`, the non-rattler coordination C*): it used to be ignored, so the stage ran to
//! its other atom. C* is 0 while no sphere has 4 contacts and rises through 5 as the packing
//! jams: the stage must stop at the first record at or past 5, the record before it below 5,
//! long before the φ = 0.72 guard.

use jam::batch::{execute_plan, plan, BatchOptions, Outcome};
use jam::output::series::read_series;
use jam::program::Overrides;
use std::path::PathBuf;

#[test]
fn reach_on_a_record_column_stops_the_stage() {
    let out = std::env::temp_dir().join(format!(
        "jam_batch-reach_row_reach_row_{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let planned = plan(
        &[PathBuf::from("tests/batch/reach_row.jam")],
        &Overrides::default(),
    )
    .unwrap();
    let opts = BatchOptions::new(&out);
    let r = execute_plan(&planned, &opts);
    assert!(matches!(r[0].1, Outcome::Done(_)), "{:?}", r[0].1);
    let rows = read_series(out.join("reach_row/base/series.parquet")).unwrap();
    let n = rows.len();
    assert!(n >= 3, "{n} records");
    assert_eq!(
        rows[0].coord_star, 0.0,
        "a loose start: no sphere has 4 contacts"
    );
    let (before, last) = (&rows[n - 2], &rows[n - 1]);
    assert!(
        last.coord_star >= 5.0,
        "stopped at C* = {}",
        last.coord_star
    );
    assert!(
        before.coord_star < 5.0,
        "the record before: C* = {}",
        before.coord_star
    );
    assert!(
        last.phi > 0.55 && last.phi < 0.70,
        "stopped at phi = {} (the guard is 0.72)",
        last.phi
    );
    let _ = std::fs::remove_dir_all(&out);
}
