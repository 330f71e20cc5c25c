//! `roadseg-dse estimate FILE`: resources, capacity, utilization and breakdown.

use super::Format;
use crate::error::Result;
use crate::evaluate::evaluate;
use crate::reference;
use crate::report::{json, text};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    point: super::PointArgs,
    /// table, json or csv (csv: the breakdown, one component per row).
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (dp, part) = a.point.load()?;
    let ev = evaluate(&dp, part)?;
    let paper = reference::is_paper_design(&dp, &ev.part.name).then(reference::paper);
    match a.format {
        Format::Json => {
            let mut m = json::evaluation(&dp.name, &ev);
            if let Some(p) = &paper {
                m.insert(
                    "paper".into(),
                    serde_json::json!({
                        "source": p.source,
                        "resources": json::resources(&p.resources),
                        "latency_ms": p.latency_ms,
                    }),
                );
            }
            println!("{}", serde_json::to_string_pretty(&m).expect("json"));
        }
        Format::Csv => print!("{}", crate::report::csv::breakdown(&ev)?),
        Format::Table => {
            println!(
                "{} on {} (speed grade {}), {} MHz\n",
                dp.name, ev.part.name, ev.speed_grade, dp.accelerator.clock_mhz
            );
            print!("{}", text::resources(&ev, paper.as_ref()));
            println!("\n{}\n", text::dsp_note(&ev, paper.as_ref()));
            println!("Breakdown");
            print!("{}", text::breakdown(&ev));
            println!("\nMemories");
            print!("{}", text::memories(&ev));
            println!("\n{}", text::timing(&ev));
            print!("{}", text::verdict(&ev));
        }
    }
    Ok(ExitCode::SUCCESS)
}
