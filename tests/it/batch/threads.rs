//! The threads each run of a batch gets.

/// `jam run --threads N`: N wins; without it RAYON_NUM_THREADS, else the cores the runs in
/// flight leave free (never fewer than one).
#[test]
fn threads_per_run_follow_the_flag_then_the_cores_left_free() {
    use jam::batch::run_threads;
    assert_eq!(run_threads(3, 8), 3);
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(run_threads(0, 1), cores);
        assert_eq!(run_threads(0, cores), 1);
        assert_eq!(run_threads(0, 4 * cores), 1);
        assert_eq!(run_threads(0, 0), cores);
    }
}
