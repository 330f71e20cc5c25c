//! Runs a sweep: counts the space, evaluates it in parallel chunks, streams `points.csv`,
//! keeps the Pareto front and the best point per objective online, and counts invalid
//! combinations by reason. Memory stays bounded by the chunk size and the front.

use super::pareto::Front;
use super::record::{self, Record};
use super::spec::SweepSpec;
use crate::config::Invalid;
use crate::error::{Error, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;

/// Points evaluated between two writes of the CSV.
const CHUNK: u64 = 1 << 16;

/// How many combinations were invalid for one reason, and one example message.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidCount {
    pub count: u64,
    pub example: String,
}

/// What a finished sweep found.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub total: u64,
    pub evaluated: u64,
    pub feasible: u64,
    /// Invalid combinations by field.
    pub invalid: BTreeMap<String, InvalidCount>,
    /// The feasible Pareto front, sorted by index.
    pub front: Vec<Record>,
    /// The best feasible point for each objective (lowest index on ties).
    pub best: Vec<Option<Record>>,
    pub seconds: f64,
}

/// Receives every evaluated point in index order (the CSV writer, a test's collector).
pub trait Sink {
    fn points(&mut self, spec: &SweepSpec, records: &[Record]) -> Result<()>;
}

/// Checks the size of a sweep against a limit, before anything runs.
pub fn check_size(spec: &SweepSpec, max_points: u64) -> Result<u64> {
    let n = spec.count();
    if n > max_points as u128 {
        return Err(Error::input(
            &spec.file,
            format!(
                "the sweep has {} points, above the limit of {} (--max-points); narrow an axis or raise the limit",
                crate::report::table::thousands(n as f64),
                crate::report::table::thousands(max_points as f64)
            ),
        ));
    }
    Ok(n as u64)
}

/// `a` beats `b` on objective `first`; ties go to the other objectives in order, so the
/// best point of an objective is also on the front. (Equal everywhere: the earlier index stays.)
fn better(a: &Record, b: &Record, first: usize, objectives: &[super::spec::Objective]) -> bool {
    let order = std::iter::once(first).chain((0..objectives.len()).filter(|&i| i != first));
    for i in order {
        let o = &objectives[i];
        let (x, y) = (a.metric(o.metric), b.metric(o.metric));
        let (x, y) = if o.maximize { (-x, -y) } else { (x, y) };
        if x != y {
            return x < y;
        }
    }
    false
}

/// Adds the accuracy of each record's arithmetic, validating the arithmetics not seen yet.
fn add_accuracy(
    spec: &SweepSpec,
    records: &mut [Record],
    cache: &mut super::accuracy::Cache,
) -> Result<()> {
    let keyed: Vec<(String, u64)> = records
        .par_iter()
        .map(|r| {
            let dp = record::point_at(spec, r.index);
            (
                super::accuracy::key(&dp, &crate::arch::Plan::new(&dp)),
                r.index,
            )
        })
        .collect();
    let mut by_key: BTreeMap<&str, super::accuracy::Accuracy> = BTreeMap::new();
    for (k, i) in &keyed {
        if !by_key.contains_key(k.as_str()) {
            let a = cache.get(&record::point_at(spec, *i))?;
            by_key.insert(k, a);
        }
    }
    for (r, (k, _)) in records.iter_mut().zip(&keyed) {
        r.set_accuracy(&by_key[k.as_str()], &spec.constraints);
    }
    Ok(())
}

/// Runs the sweep, feeding `sink` in index order; `progress` is told the points done.
/// `accuracy` validates each distinct arithmetic (needed when an objective or constraint
/// is an accuracy figure).
pub fn run(
    spec: &SweepSpec,
    max_points: u64,
    sink: &mut dyn Sink,
    progress: &dyn Fn(u64),
    mut accuracy: Option<&mut super::accuracy::Cache>,
) -> Result<Outcome> {
    let total = check_size(spec, max_points)?;
    let start = std::time::Instant::now();
    let nobj = spec.objectives.len();
    let mut front: Front<Record> = Front::new(nobj);
    let mut best: Vec<Option<Record>> = vec![None; nobj];
    let mut invalid: BTreeMap<String, InvalidCount> = BTreeMap::new();
    let (mut evaluated, mut feasible) = (0u64, 0u64);

    let mut lo = 0u64;
    while lo < total {
        let hi = (lo + CHUNK).min(total);
        let results: Vec<std::result::Result<Record, Invalid>> = (lo..hi)
            .into_par_iter()
            .map(|i| record::evaluate(spec, i))
            .collect();
        let mut records = Vec::with_capacity(results.len());
        for r in results {
            match r {
                Ok(rec) => records.push(rec),
                Err(inv) => {
                    let e = invalid.entry(inv.field).or_insert(InvalidCount {
                        count: 0,
                        example: inv.message,
                    });
                    e.count += 1;
                }
            }
        }
        if let Some(cache) = accuracy.as_deref_mut() {
            add_accuracy(spec, &mut records, cache)?;
        }
        sink.points(spec, &records)?;
        evaluated += records.len() as u64;
        // Chunk fronts in parallel, merged in order.
        let sub: Vec<Front<Record>> = records
            .par_chunks(4096)
            .map(|c| {
                let mut f = Front::new(nobj);
                for r in c.iter().filter(|r| r.feasible()) {
                    f.insert(r.key(&spec.objectives), r.index, *r);
                }
                f
            })
            .collect();
        for f in sub {
            front.merge(f);
        }
        for r in records.iter().filter(|r| r.feasible()) {
            feasible += 1;
            for (i, b) in best.iter_mut().enumerate() {
                if b.as_ref()
                    .is_none_or(|cur| better(r, cur, i, &spec.objectives))
                {
                    *b = Some(*r);
                }
            }
        }
        progress(hi);
        lo = hi;
    }
    Ok(Outcome {
        total,
        evaluated,
        feasible,
        invalid,
        front: front.into_sorted().into_iter().map(|m| m.2).collect(),
        best,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Column names of points.csv / pareto.csv.
pub fn csv_header(spec: &SweepSpec) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    for a in &spec.axes {
        if a.param.short != "part" && a.param.short != "speed_grade" {
            h.push(a.param.short.to_string());
        }
    }
    for c in [
        "part",
        "speed_grade",
        "lut",
        "ff",
        "dsp",
        "bram36",
        "uram",
        "lut_util",
        "ff_util",
        "dsp_util",
        "bram36_util",
        "uram_util",
        "cycles",
        "latency_ms",
        "fps",
        "gops",
        "dsp_efficiency",
        "max_f",
        "agreement",
        "fits",
        "meets_constraints",
        "feasible",
        "violations",
    ] {
        h.push(c.to_string());
    }
    h
}

/// The value a CSV cell holds for `v`: rounded to 6 decimals (what reading the CSV back gives).
pub fn csv_value(v: f64) -> f64 {
    if !v.is_finite() || (v.fract() == 0.0 && v.abs() < 1e15) {
        v
    } else {
        (v * 1e6).round() / 1e6
    }
}

/// A number as CSV text: integers as integers, others rounded to 6 decimals in their
/// shortest form (ryu), so rows stay short and identical from run to run.
fn num(out: &mut String, v: f64) {
    if v.is_infinite() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        out.push_str(itoa::Buffer::new().format(v as i64));
    } else {
        let r = csv_value(v);
        if r.fract() == 0.0 && r.abs() < 1e15 {
            out.push_str(itoa::Buffer::new().format(r as i64));
        } else {
            out.push_str(ryu::Buffer::new().format(r));
        }
    }
}

/// One CSV row (no quoting needed: every field is a number, a name or a `;` list).
pub fn csv_row(spec: &SweepSpec, r: &Record, out: &mut String) {
    use std::fmt::Write as _;
    out.push_str(itoa::Buffer::new().format(r.index));
    let mut part = spec.base.target.part.as_str();
    let mut grade = spec.base.target.speed_grade.as_str();
    for (a, vi) in spec.axes.iter().zip(super::space::decode(spec, r.index)) {
        match (a.param.short, &a.values[vi]) {
            ("part", super::params::Value::Text(t)) => part = t,
            ("speed_grade", super::params::Value::Text(t)) => grade = t,
            (_, v) => {
                let _ = write!(out, ",{v}");
            }
        }
    }
    let _ = write!(out, ",{part},{grade}");
    for k in crate::resources::Kind::ALL {
        out.push(',');
        num(out, r.resources.get(k));
    }
    for k in crate::resources::Kind::ALL {
        out.push(',');
        num(out, r.utilization.get(k));
    }
    out.push(',');
    out.push_str(itoa::Buffer::new().format(r.cycles));
    for v in [r.latency_ms, r.fps, r.gops, r.dsp_efficiency] {
        out.push(',');
        num(out, v);
    }
    // Accuracy columns stay empty when the sweep does not validate.
    for v in [r.max_f, r.agreement] {
        out.push(',');
        if v.is_finite() {
            num(out, v);
        }
    }
    let _ = writeln!(
        out,
        ",{},{},{},{}",
        r.fits,
        r.meets_constraints,
        r.feasible(),
        r.violation_list()
    );
}

/// Streams rows to a CSV file: chunks are formatted in parallel, and a writer thread puts
/// them on disk while the next chunk is evaluated.
pub struct CsvSink<W: Write + Send + 'static> {
    tx: Option<std::sync::mpsc::SyncSender<String>>,
    writer: Option<std::thread::JoinHandle<std::io::Result<W>>>,
    path: String,
}

impl<W: Write + Send + 'static> CsvSink<W> {
    pub fn new(mut w: W, spec: &SweepSpec, path: &str) -> Result<Self> {
        writeln!(w, "{}", csv_header(spec).join(",")).map_err(|e| Error::io(path, e))?;
        let (tx, rx) = std::sync::mpsc::sync_channel::<String>(2);
        let writer = std::thread::spawn(move || {
            for chunk in rx {
                w.write_all(chunk.as_bytes())?;
            }
            w.flush()?;
            Ok(w)
        });
        Ok(CsvSink {
            tx: Some(tx),
            writer: Some(writer),
            path: path.to_string(),
        })
    }

    /// Waits for the writer; returns the writer or the first write error.
    pub fn finish(mut self) -> Result<W> {
        self.join()
    }

    fn join(&mut self) -> Result<W> {
        drop(self.tx.take());
        let h = self.writer.take().expect("joined once");
        match h.join() {
            Ok(r) => r.map_err(|e| Error::io(&self.path, e)),
            Err(_) => Err(Error::Invalid(format!(
                "{}: the CSV writer thread failed",
                self.path
            ))),
        }
    }
}

impl<W: Write + Send + 'static> Drop for CsvSink<W> {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = self.join();
        }
    }
}

/// Formats `records` as CSV rows, in parallel, in order.
pub fn csv_rows(spec: &SweepSpec, records: &[Record]) -> String {
    let parts: Vec<String> = records
        .par_chunks(2048)
        .map(|c| {
            let mut s = String::with_capacity(c.len() * 200);
            for r in c {
                csv_row(spec, r, &mut s);
            }
            s
        })
        .collect();
    parts.concat()
}

impl<W: Write + Send + 'static> Sink for CsvSink<W> {
    fn points(&mut self, spec: &SweepSpec, records: &[Record]) -> Result<()> {
        let s = csv_rows(spec, records);
        let sent = self.tx.as_ref().is_some_and(|tx| tx.send(s).is_ok());
        if !sent {
            // The writer stopped: surface its error.
            return self.join().map(|_| ());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    struct Collect(Vec<Record>);
    impl Sink for Collect {
        fn points(&mut self, _: &SweepSpec, r: &[Record]) -> Result<()> {
            self.0.extend_from_slice(r);
            Ok(())
        }
    }

    fn spec(axes: &str) -> SweepSpec {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let src = format!("base = \"paper_xcku115.toml\"\n[axes]\n{axes}\n");
        SweepSpec::parse(&src, "t.toml", &dir).unwrap()
    }

    #[test]
    fn invalid_points_are_counted_by_field() {
        let s = spec("kernel = [3, 4, 5]\nconv_units = [32, 64]");
        let mut c = Collect(Vec::new());
        let o = run(&s, 100, &mut c, &|_| {}, None).unwrap();
        assert_eq!(o.total, 6);
        assert_eq!(o.evaluated, 4);
        assert_eq!(o.invalid["network.kernel"].count, 2);
        let idx: Vec<u64> = c.0.iter().map(|r| r.index).collect();
        assert_eq!(idx, vec![0, 1, 4, 5]);
    }

    #[test]
    fn too_large_is_refused_before_running() {
        let s = spec("conv_units = { from = 1, to = 1000, step = 1 }\nclock_mhz = { from = 1, to = 1000, step = 1 }");
        let e = check_size(&s, 10_000).unwrap_err().to_string();
        assert!(
            e.contains("1,000,000 points") && e.contains("10,000"),
            "{e}"
        );
    }

    #[test]
    fn front_and_best_match_brute_force() {
        let s = spec("conv_units = [8, 16, 32, 64]\nfilters_per_unit = [1, 2, 4]\nclock_mhz = [200, 350]\npart = [\"xcku115\", \"xcku040\"]");
        let mut c = Collect(Vec::new());
        let o = run(&s, 1000, &mut c, &|_| {}, None).unwrap();
        let pts: Vec<_> =
            c.0.iter()
                .filter(|r| r.feasible())
                .map(|r| (r.key(&s.objectives), r.index))
                .collect();
        let expect = super::super::pareto::brute_force(&pts, s.objectives.len());
        let got: Vec<u64> = o.front.iter().map(|r| r.index).collect();
        assert_eq!(got, expect);
        let lat =
            c.0.iter()
                .filter(|r| r.feasible())
                .map(|r| r.latency_ms)
                .fold(f64::INFINITY, f64::min);
        assert_eq!(o.best[0].unwrap().latency_ms, lat);
        // The best point of every objective is on the front.
        for b in o.best.iter().flatten() {
            assert!(got.contains(&b.index), "best #{} is on the front", b.index);
        }
    }
}
