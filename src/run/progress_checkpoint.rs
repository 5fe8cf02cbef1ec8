//! Mid-run progress checkpoints: `<run folder>/progress.ckpt`, everything a run carries from
//! one step to the next, written at a record once the wall-time interval has passed, so that a
//! run killed at any moment and started again with the same command resumes from its last
//! checkpoint and ends with the files of an uninterrupted run, bit for bit.
//!
//! Owns: the checkpoint's contents, its file name, its interval. May not touch: the engine's
//! byte format (the engine's), the checksum trailer (the output's), the stage loop (the
//! runner's).

use super::settle::{RestTest, SettleWatch};
use crate::criteria::series::SeriesRow;
use crate::math::Matrix;
use crate::output::checkpoint_file::{read_checkpoint, write_checkpoint};
use crate::output::checksum::FileRecord;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The file name of a run's progress checkpoint, in its run folder.
pub const PROGRESS_CHECKPOINT: &str = "progress.ckpt";

/// The interval of wall time between two progress checkpoints of `jam run` unless
/// `--checkpoint-every` says otherwise.
pub const DEFAULT_CHECKPOINT_INTERVAL: Duration = Duration::from_secs(5 * 60);

/// Leads the checkpoint's payload (before the checksum trailer): name and format version.
const MAGIC: &[u8; 8] = b"JAMPROG\0";
const FORMAT: u32 = 1;

/// Everything a run carries between two steps, at a record of a stepping stage.
///
/// What it holds: the engine's state ([`crate::engine::Engine::checkpoint`]), the stage being
/// run and where it started (step, time, cell), the stop conditions' state (the side each
/// `=` target started on, the `jammed`/`unjammed` hold counters, each stop quantity's value at
/// the stage start, the settling quantity's values, `consolidate`'s hold of the cell, the
/// stage's largest overlap), the record rule's last coordinate and step, the series rows recorded so
/// far (the series file is rewritten from them), the warnings logged, and the size and
/// checksum of each save written so far. The previous record, kept for increments
/// (second-order work), is not stored: the checkpoint is taken just after a record, and the
/// restored engine gives that record again. The engine draws no random numbers, so there is no
/// RNG state. A checkpoint carries its run's input hash (the cache key) and a BLAKE3 checksum
/// ([`crate::output::checkpoint_file`]); one of another input, one that fails its checksum or
/// does not decode, or one whose saves are no longer as written, is ignored with a log line and
/// the run starts over.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ProgressCheckpoint {
    /// The run's input hash: a checkpoint of another input is not resumed.
    pub input_hash: String,
    /// The engine's state bytes, settled (the record just before settled it).
    pub engine: Vec<u8>,
    /// Every series row recorded so far, in order.
    pub rows: Vec<SeriesRow>,
    /// The warnings logged so far (stages that ended on their bound).
    pub warnings: Vec<String>,
    /// The saves written so far, with their sizes and checksums: a checkpoint whose saves are
    /// no longer as written is not resumed (the stages that wrote them would not run again).
    pub saves: Vec<FileRecord>,
    /// Where the stage in progress stands.
    pub stage: StageProgress,
}

/// The state of the stage loop just after one of its records.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StageProgress {
    /// The stage's index in the run's path.
    pub index: u32,
    /// The engine's step at the stage start.
    pub start_step: u64,
    /// The simulated time at the stage start (s).
    pub start_time_s: f64,
    /// The cell matrix at the stage start (m).
    pub start_cell: Matrix,
    /// Per stop atom: the side of its `=` target it started on, once seen.
    pub reach_sign: Vec<Option<f64>>,
    /// Per stop atom: its quantity at the stage start (the progress display's origin).
    pub stop_start: Vec<Option<f64>>,
    /// The `jammed` / `unjammed` hold counters.
    pub watch: WatchCounters,
    /// The record rule's coordinate at the last record.
    pub last_coord: f64,
    /// The stage's step count at the last record.
    pub last_record_step: u64,
    /// The largest overlap ratio of the stage so far (its warning is given at the stage end).
    pub overlap_max: f64,
    /// The settling quantity's first and latest values of the stage.
    pub settle: SettleWatch,
    /// `consolidate`'s proof of rest: since when the cell is held.
    pub rest: RestTest,
}

/// The counters of the `jammed` / `unjammed` stop conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WatchCounters {
    /// Consecutive jammed records.
    pub above: u32,
    /// Consecutive stress-free records.
    pub below: u32,
    /// Records seen in the stage.
    pub seen: u32,
    /// The record count at which the jammed hold was first met.
    pub jammed_at: Option<u32>,
    /// The record count at which the stress-free hold was first met.
    pub unjammed_at: Option<u32>,
}

/// What a run folder offers to resume from.
#[derive(Debug)]
pub enum Found {
    /// No progress checkpoint.
    Nothing,
    /// A checkpoint that cannot be resumed, and why (for the log).
    Ignored(String),
    /// A checkpoint of this input.
    Resume(Box<ProgressCheckpoint>),
}

/// The progress checkpoint's path in a run folder.
pub fn checkpoint_path(run_dir: &Path) -> PathBuf {
    run_dir.join(PROGRESS_CHECKPOINT)
}

/// Writes `c` atomically with its checksum into `run_dir`; returns its size in bytes.
pub fn write(run_dir: &Path, c: &ProgressCheckpoint) -> Result<usize, String> {
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&FORMAT.to_le_bytes());
    bincode::serialize_into(&mut bytes, c)
        .map_err(|e| format!("progress checkpoint: cannot encode ({e})"))?;
    let path = checkpoint_path(run_dir);
    write_checkpoint(&path, &bytes).map_err(|e| e.to_string())?;
    Ok(bytes.len())
}

/// Reads the progress checkpoint of `run_dir`, if any, and says whether it may be resumed by
/// a run of `input_hash`.
pub fn find(run_dir: &Path, input_hash: &str) -> Found {
    let path = checkpoint_path(run_dir);
    if std::fs::symlink_metadata(&path).is_err() {
        return Found::Nothing;
    }
    let why = "the run starts over";
    let bytes = match read_checkpoint(&path, why) {
        Ok(b) => b,
        Err(e) => return Found::Ignored(e),
    };
    let ignored = |what: String| Found::Ignored(format!("{}: {what}; {why}", path.display()));
    let head = MAGIC.len() + 4;
    if bytes.len() < head || &bytes[..MAGIC.len()] != MAGIC {
        return ignored("not a progress checkpoint".into());
    }
    let format = u32::from_le_bytes(bytes[MAGIC.len()..head].try_into().unwrap_or([0; 4]));
    if format != FORMAT {
        return ignored(format!(
            "progress checkpoint format {format}, this build reads {FORMAT}"
        ));
    }
    let c: ProgressCheckpoint = match bincode::deserialize(&bytes[head..]) {
        Ok(c) => c,
        Err(e) => return ignored(format!("cannot decode ({e})")),
    };
    if c.input_hash != input_hash {
        return ignored(format!(
            "made for another input (input hash {}, this run's is {input_hash}: the program, \
             a file it reads or the jam build changed)",
            c.input_hash
        ));
    }
    Found::Resume(Box::new(c))
}

/// Removes the progress checkpoint of `run_dir` (none is fine).
pub fn remove(run_dir: &Path) -> Result<(), String> {
    let path = checkpoint_path(run_dir);
    match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(format!("{}: cannot remove ({e})", path.display()))
        }
        _ => Ok(()),
    }
}

/// `--checkpoint-every`: a duration such as `5min`, `30s`, `1h 30m` or `250ms`; `0` or `off`
/// writes no progress checkpoint (`None`).
pub fn parse_interval(text: &str) -> Result<Option<Duration>, String> {
    let t = text.trim();
    if t == "0" || t.eq_ignore_ascii_case("off") {
        return Ok(None);
    }
    let d = humantime::parse_duration(t).map_err(|e| {
        format!(
            "`{text}` is not a duration ({e}): write one such as 5min, 30s, 1h or 250ms, or 0 / \
             off for no progress checkpoints"
        )
    })?;
    Ok((!d.is_zero()).then_some(d))
}

/// When the next progress checkpoint is due: the interval since the last one (or the start).
#[derive(Clone, Copy, Debug)]
pub struct CheckpointClock {
    every: Option<Duration>,
    last: Instant,
}

impl CheckpointClock {
    /// A clock started now; `None` is never due.
    pub fn new(every: Option<Duration>) -> CheckpointClock {
        CheckpointClock {
            every,
            last: Instant::now(),
        }
    }

    /// Whether the interval has passed since the last checkpoint.
    pub fn due(&self) -> bool {
        self.every.is_some_and(|e| self.last.elapsed() >= e)
    }

    /// A checkpoint was written now.
    pub fn written(&mut self) {
        self.last = Instant::now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_parse_with_units_and_zero_or_off_disables() {
        assert_eq!(
            parse_interval("5min").unwrap(),
            Some(Duration::from_secs(300))
        );
        assert_eq!(
            parse_interval("1h 30m").unwrap(),
            Some(Duration::from_secs(5400))
        );
        assert_eq!(
            parse_interval("250ms").unwrap(),
            Some(Duration::from_millis(250))
        );
        assert_eq!(parse_interval("0").unwrap(), None);
        assert_eq!(parse_interval("off").unwrap(), None);
        assert_eq!(parse_interval("0s").unwrap(), None);
        let e = parse_interval("5 parsecs").unwrap_err();
        assert!(e.contains("5min") && e.contains("off"), "{e}");
        assert!(parse_interval("-1s").is_err());
    }

    fn sample(hash: &str) -> ProgressCheckpoint {
        ProgressCheckpoint {
            input_hash: hash.into(),
            engine: vec![1, 2, 3],
            rows: Vec::new(),
            warnings: vec!["w".into()],
            saves: Vec::new(),
            stage: StageProgress {
                index: 2,
                start_step: 7,
                start_time_s: -0.0,
                start_cell: Matrix::identity() * 1e-3,
                reach_sign: vec![None, Some(-1.0)],
                stop_start: vec![Some(f64::NAN)],
                watch: WatchCounters {
                    above: 1,
                    below: 0,
                    seen: 4,
                    jammed_at: Some(3),
                    unjammed_at: None,
                },
                last_coord: 0.1 + 0.2,
                last_record_step: 6,
                overlap_max: 0.0,
                settle: SettleWatch::default(),
                rest: RestTest::default(),
            },
        }
    }

    #[test]
    fn a_checkpoint_round_trips_its_floats_and_is_refused_for_another_input_or_a_flip() {
        let d = std::env::temp_dir().join(format!("jam-progress-ckpt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        assert!(matches!(find(&d, "a"), Found::Nothing));
        write(&d, &sample("a")).unwrap();
        let Found::Resume(c) = find(&d, "a") else {
            panic!("not resumable")
        };
        let s = &c.stage;
        assert_eq!(s.start_time_s.to_bits(), (-0.0f64).to_bits());
        assert_eq!(s.last_coord.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(
            s.stop_start[0].unwrap().to_bits(),
            f64::NAN.to_bits(),
            "NaN kept bit for bit"
        );
        assert_eq!(s.start_cell, Matrix::identity() * 1e-3);
        assert_eq!(s.watch.jammed_at, Some(3));
        assert_eq!((c.engine.as_slice(), s.index), ([1u8, 2, 3].as_slice(), 2));
        match find(&d, "b") {
            Found::Ignored(why) => assert!(why.contains("another input"), "{why}"),
            other => panic!("{other:?}"),
        }
        let p = checkpoint_path(&d);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[12] ^= 0x10;
        std::fs::write(&p, &bytes).unwrap();
        match find(&d, "a") {
            Found::Ignored(why) => assert!(why.contains("checksum"), "{why}"),
            other => panic!("{other:?}"),
        }
        remove(&d).unwrap();
        assert!(!p.exists());
        remove(&d).unwrap();
        let _ = std::fs::remove_dir_all(&d);
    }
}
