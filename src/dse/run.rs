//! A sweep from file to report folder: points.csv streamed, then pareto.csv,
//! summary.md, summary.json and the plots, all staged and swapped into place at the end.

use super::record::Record;
use super::spec::SweepSpec;
use super::summary::{self, Summary};
use super::sweep::{self, CsvSink, Sink};
use crate::error::{Error, Result};
use crate::report::sweep_plots::PlotCells;
use crate::util::fsio::{write_atomic, StagedDir};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Options of a sweep run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub max_points: u64,
    /// Draw a progress bar on stderr (only when it is a terminal).
    pub progress: bool,
    /// Validate this many of the best Pareto points with the bit-accurate datapath
    /// (`None`: the sweep file's `[validate] picks`).
    pub validate: Option<usize>,
    /// Validation options, when given on the command line instead of the sweep file.
    pub accuracy: Option<super::accuracy::Options>,
}

/// Runs `spec` and writes its report folder; returns the summary and the folder.
pub fn run_to_dir(spec: &SweepSpec, opts: &RunOptions) -> Result<(Summary, PathBuf)> {
    // Refuse an oversized sweep before touching the disk.
    let total = sweep::check_size(spec, opts.max_points)?;
    let staged = StagedDir::new(&opts.out)?;
    let points_path = staged.path("points.csv");
    let pname = opts.out.join("points.csv").display().to_string();
    let file = std::fs::File::create(&points_path).map_err(|e| Error::io(&pname, e))?;
    let csv = CsvSink::new(
        std::io::BufWriter::with_capacity(1 << 20, file),
        spec,
        &pname,
    )?;
    let mut sink = ReportSink {
        csv,
        cells: PlotCells::default(),
    };

    let bar = (opts.progress && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} points  {per_sec}  eta {eta}",
            )
            .expect("valid template"),
        );
        b
    });
    let progress = |done: u64| {
        if let Some(b) = &bar {
            b.set_position(done);
        }
    };
    let picks = opts.validate.unwrap_or(spec.validate.picks);
    let mut cache = if spec.needs_accuracy() || picks > 0 {
        let o = match &opts.accuracy {
            Some(o) => o.clone(),
            None => super::accuracy::options(spec)?,
        };
        Some(super::accuracy::Cache::new(o)?)
    } else {
        None
    };
    let outcome = sweep::run(spec, opts.max_points, &mut sink, &progress, cache.as_mut())?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let cells = sink.cells;
    sink.csv.finish()?;

    let summary = summary::build(spec, &outcome, cache.as_mut(), picks)?;
    let mut pareto = sweep::csv_header(spec).join(",");
    pareto.push('\n');
    pareto.push_str(&sweep::csv_rows(spec, &outcome.front));
    write_atomic(&staged.path("pareto.csv"), pareto.as_bytes())?;
    write_atomic(
        &staged.path("summary.json"),
        crate::report::sweep::json(&summary).as_bytes(),
    )?;
    write_atomic(
        &staged.path("summary.md"),
        crate::report::sweep::markdown(&summary).as_bytes(),
    )?;
    let front: Vec<(f64, f64, f64)> = outcome
        .front
        .iter()
        .map(|r| {
            let v = sweep::csv_value;
            (v(r.latency_ms), v(r.resources.dsp), v(r.resources.bram36))
        })
        .collect();
    crate::report::sweep_plots::draw(&staged.path(""), &summary, &cells, &front)?;
    let dir = staged.commit()?;
    Ok((summary, dir))
}

/// The default report folder of a sweep: `reports/<name>/`.
pub fn default_out(spec: &SweepSpec) -> PathBuf {
    Path::new("reports").join(&spec.name)
}

/// The sweep's sink for a report: the CSV stream and the plot cells.
struct ReportSink<W: std::io::Write + Send + 'static> {
    csv: CsvSink<W>,
    cells: PlotCells,
}

impl<W: std::io::Write + Send + 'static> Sink for ReportSink<W> {
    fn points(&mut self, spec: &SweepSpec, records: &[Record]) -> Result<()> {
        self.csv.points(spec, records)?;
        let parts: Vec<PlotCells> = records
            .par_chunks(4096)
            .map(|c| {
                let mut p = PlotCells::default();
                for r in c {
                    p.add(
                        r.index,
                        r.latency_ms,
                        r.resources.dsp,
                        r.resources.bram36,
                        r.feasible(),
                    );
                }
                p
            })
            .collect();
        for p in parts {
            self.cells.merge(p);
        }
        Ok(())
    }
}
