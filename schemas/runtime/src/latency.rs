//! In-band latency: how long messages take between processes, measured by their receivers.
//!
//! Every message carries its publish time ([`schemas::Stamp::publish_ns`], `CLOCK_MONOTONIC`,
//! one clock for all processes on the machine); the receiver takes `receive - publish`
//! when its read returns. The hops:
//!
//! - `sensors`: physics publishes a leg's sensors -> that leg has them;
//! - `state`: a leg publishes its state -> a leg observing it has it;
//! - `command`: a leg publishes its command -> physics has it;
//! - `reaction`: a leg has its sensors -> it publishes its command (its own work);
//! - `tick`: physics publishes the first sensors of tick k -> it has the last command of k.
//!
//! Besides the hops, physics on the realtime clock records how late each tick starts
//! against its schedule (`tick_start`). Each process keeps hdrhistograms (nanoseconds,
//! three significant digits) and writes them into the run directory when it ends; the
//! supervisor merges the files of all processes.

use std::collections::BTreeMap;
use std::path::Path;

use hdrhistogram::Histogram;
use hdrhistogram::serialization::{Deserializer, Serializer, V2Serializer};

/// The largest duration a histogram tells apart (a minute); fixed bounds, so recording
/// never allocates.
const MAX_NS: u64 = 60_000_000_000;

/// What a histogram measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Series {
    Sensors,
    State,
    Command,
    Reaction,
    Tick,
    /// Realtime clock: how late physics starts a tick against its schedule.
    TickStart,
}

impl Series {
    /// The five hops between and through processes, in the order a tick makes them.
    pub const HOPS: [Series; 5] = [Series::Sensors, Series::State, Series::Reaction, Series::Command, Series::Tick];

    pub fn name(self) -> &'static str {
        match self {
            Series::Sensors => "sensors",
            Series::State => "state",
            Series::Command => "command",
            Series::Reaction => "reaction",
            Series::Tick => "tick",
            Series::TickStart => "tick_start",
        }
    }

    fn from_name(name: &str) -> Option<Series> {
        [Series::TickStart].into_iter().chain(Series::HOPS).find(|s| s.name() == name)
    }
}

/// Percentiles of one series, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

/// One process's (or, merged, a run's) latency histograms.
#[derive(Debug, Clone, Default)]
pub struct LatencyRecorder {
    series: BTreeMap<Series, Histogram<u64>>,
}

impl LatencyRecorder {
    pub fn new() -> LatencyRecorder {
        LatencyRecorder::default()
    }

    /// Record one duration in nanoseconds (beyond a minute it counts as a minute).
    pub fn record(&mut self, series: Series, nanoseconds: u64) {
        self.series
            .entry(series)
            .or_insert_with(|| Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid bounds"))
            .saturating_record(nanoseconds);
    }

    /// Record `received_ns - publish_ns` (zero if the clocks disagree by rounding).
    pub fn record_since(&mut self, series: Series, publish_ns: u64, received_ns: u64) {
        self.record(series, received_ns.saturating_sub(publish_ns));
    }

    pub fn percentiles(&self, series: Series) -> Option<Percentiles> {
        let h = self.series.get(&series).filter(|h| !h.is_empty())?;
        let us = |ns: u64| ns as f64 / 1e3;
        Some(Percentiles {
            count: h.len(),
            p50_us: us(h.value_at_quantile(0.5)),
            p90_us: us(h.value_at_quantile(0.9)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
        })
    }

    /// The CDF of a series as (microseconds, fraction at or below), one point per recorded
    /// value bucket.
    pub fn cdf(&self, series: Series) -> Vec<(f64, f64)> {
        let Some(h) = self.series.get(&series).filter(|h| !h.is_empty()) else { return Vec::new() };
        h.iter_recorded().map(|v| (h.highest_equivalent(v.value_iterated_to()) as f64 / 1e3, v.quantile_iterated_to())).collect()
    }

    pub fn merge(&mut self, other: &LatencyRecorder) {
        for (series, histogram) in &other.series {
            self.add(*series, histogram);
        }
    }

    fn add(&mut self, series: Series, histogram: &Histogram<u64>) {
        match self.series.get_mut(&series) {
            Some(mine) => mine.add(histogram).expect("histograms with the same bounds add"),
            None => {
                self.series.insert(series, histogram.clone());
            }
        }
    }

    /// Write the histograms to `path` (the file is replaced).
    pub fn save(&self, path: &Path) -> Result<(), LatencyFileError> {
        let mut bytes = Vec::new();
        for (series, histogram) in &self.series {
            let mut encoded = Vec::new();
            V2Serializer::new()
                .serialize(histogram, &mut encoded)
                .map_err(|e| LatencyFileError::Encode { series: series.name(), why: format!("{e:?}") })?;
            bytes.push(series.name().len() as u8);
            bytes.extend_from_slice(series.name().as_bytes());
            bytes.extend_from_slice(&(encoded.len() as u32).to_le_bytes());
            bytes.extend_from_slice(&encoded);
        }
        std::fs::write(path, bytes).map_err(|source| LatencyFileError::Io { path: path.to_path_buf(), source })
    }

    pub fn load(path: &Path) -> Result<LatencyRecorder, LatencyFileError> {
        let bytes = std::fs::read(path).map_err(|source| LatencyFileError::Io { path: path.to_path_buf(), source })?;
        let corrupt = || LatencyFileError::Corrupt { path: path.to_path_buf() };
        let mut recorder = LatencyRecorder::new();
        let mut rest = bytes.as_slice();
        while let Some((&name_len, after)) = rest.split_first() {
            let (name, after) = after.split_at_checked(name_len as usize).ok_or_else(corrupt)?;
            let (len, after) = after.split_at_checked(4).ok_or_else(corrupt)?;
            let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
            let (mut encoded, after) = after.split_at_checked(len).ok_or_else(corrupt)?;
            let series = std::str::from_utf8(name).ok().and_then(Series::from_name).ok_or_else(corrupt)?;
            let histogram: Histogram<u64> = Deserializer::new().deserialize(&mut encoded).map_err(|_| corrupt())?;
            recorder.add(series, &histogram);
            rest = after;
        }
        Ok(recorder)
    }

    /// Every `*.hdr` file in `dir` merged (none: empty).
    pub fn load_dir(dir: &Path) -> Result<LatencyRecorder, LatencyFileError> {
        let mut merged = LatencyRecorder::new();
        for recorder in LatencyRecorder::load_each(dir)?.values() {
            merged.merge(recorder);
        }
        Ok(merged)
    }

    /// Every `*.hdr` file in `dir`, by file stem (`<process>-<incarnation>`, as
    /// `RunPaths::save_latency` names them).
    pub fn load_each(dir: &Path) -> Result<BTreeMap<String, LatencyRecorder>, LatencyFileError> {
        let mut each = BTreeMap::new();
        let Ok(entries) = std::fs::read_dir(dir) else { return Ok(each) };
        for entry in entries.flatten() {
            let path = entry.path();
            if let (Some("hdr"), Some(stem)) = (path.extension().and_then(|e| e.to_str()), path.file_stem().and_then(|s| s.to_str())) {
                each.insert(stem.to_string(), LatencyRecorder::load(&path)?);
            }
        }
        Ok(each)
    }
}

/// A latency file that could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum LatencyFileError {
    #[error("{path}: {source}")]
    Io { path: std::path::PathBuf, source: std::io::Error },
    #[error("cannot encode the {series} histogram: {why}")]
    Encode { series: &'static str, why: String },
    #[error("{path} is not a latency file")]
    Corrupt { path: std::path::PathBuf },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_in_microseconds() {
        let mut recorder = LatencyRecorder::new();
        for us in 1..=1000u64 {
            recorder.record(Series::Sensors, us * 1000);
        }
        let p = recorder.percentiles(Series::Sensors).unwrap();
        assert_eq!(p.count, 1000);
        assert!((p.p50_us - 500.0).abs() < 1.0, "{p:?}");
        assert!((p.p99_us - 990.0).abs() < 1.0, "{p:?}");
        assert!((p.max_us - 1000.0).abs() < 1.0, "{p:?}");
        assert!(recorder.percentiles(Series::Tick).is_none(), "nothing recorded, no percentiles");
    }

    #[test]
    fn files_of_several_processes_merge_into_one_histogram_per_series() {
        let dir = tempfile_dir();
        for (i, value) in [(0, 10_000u64), (1, 30_000)] {
            let mut recorder = LatencyRecorder::new();
            recorder.record(Series::State, value);
            recorder.record(Series::TickStart, value);
            recorder.save(&dir.join(format!("p{i}.hdr"))).unwrap();
        }
        let merged = LatencyRecorder::load_dir(&dir).unwrap();
        assert_eq!(merged.percentiles(Series::State).unwrap().count, 2);
        assert!((merged.percentiles(Series::State).unwrap().max_us - 30.0).abs() < 0.1);
        assert_eq!(merged.percentiles(Series::TickStart).unwrap().count, 2);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_file_that_is_not_ours_is_an_error_naming_it() {
        let dir = tempfile_dir();
        let path = dir.join("junk.hdr");
        std::fs::write(&path, [5, b'x']).unwrap();
        assert!(LatencyRecorder::load(&path).unwrap_err().to_string().contains("junk.hdr"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    fn tempfile_dir() -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("hexapod-latency-test-{}-{:?}", std::process::id(), std::thread::current().id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}
