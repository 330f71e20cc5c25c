//! `roadseg-dse devices`: the part database.

use super::Format;
use crate::device::builtin;
use crate::error::Result;
use crate::report::table::{thousands, Table};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// table, json or csv.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let parts = builtin();
    match a.format {
        Format::Json => {
            println!(
                "{}",
                serde_json::to_string_pretty(&parts).expect("parts serialize")
            );
        }
        Format::Csv => {
            println!("part,family,lut,ff,dsp,bram36,uram,speed_grade,dsp_fmax_mhz,bram_fmax_mhz,uram_fmax_mhz");
            for p in parts {
                for g in &p.speed_grades {
                    println!(
                        "{},{},{},{},{},{},{},{},{},{},{}",
                        p.name,
                        p.family.name(),
                        p.lut,
                        p.ff,
                        p.dsp,
                        p.bram36,
                        p.uram,
                        g.grade,
                        g.dsp_fmax_mhz,
                        g.bram_fmax_mhz,
                        g.uram_fmax_mhz.map(|v| v.to_string()).unwrap_or_default()
                    );
                }
            }
        }
        Format::Table => {
            let mut t = Table::new([
                "part",
                "family",
                "LUT",
                "FF",
                "DSP",
                "BRAM36 tiles",
                "URAM",
                "DSP fmax (MHz) by grade",
                "BRAM fmax (MHz) by grade",
            ]);
            for p in parts {
                let by = |f: &dyn Fn(&crate::device::SpeedGrade) -> f64| {
                    p.speed_grades
                        .iter()
                        .map(|g| format!("{}: {}", g.grade, f(g)))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                t.row([
                    p.name.clone(),
                    p.family.name().to_string(),
                    thousands(p.lut as f64),
                    thousands(p.ff as f64),
                    thousands(p.dsp as f64),
                    thousands(p.bram36 as f64),
                    thousands(p.uram as f64),
                    by(&|g| g.dsp_fmax_mhz),
                    by(&|g| g.bram_fmax_mhz),
                ]);
            }
            print!("{}", t.render());
            println!(
                "\nBRAM36 counts 36 kbit tiles (each holds two RAMB18). The XCKU115 has 2,160: the paper's\n\
                 Table II prints 2,688, but its own 70.05 % is 1,513 / 2,160. A part not listed can be given\n\
                 as [target.custom_part] in a design point or as a TOML file to --part."
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
