//! `roadseg-dse fit FILE`: exit 0 if the design fits, 1 listing each violation, 2 on bad input.

use super::Format;
use crate::error::Result;
use crate::evaluate::evaluate;
use crate::report::{json, text};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// A design point (TOML).
    file: PathBuf,
    /// Check against this part instead of the file's target (a name, or a part TOML).
    #[arg(long)]
    part: Option<String>,
    /// Speed grade on the part (default: the file's).
    #[arg(long, allow_hyphen_values = true)]
    speed_grade: Option<String>,
    /// table or json.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (dp, part) = super::load_point(&a.file, a.part.as_deref(), a.speed_grade.as_deref())?;
    let ev = evaluate(&dp, part)?;
    match a.format {
        Format::Json => {
            let mut m = json::evaluation(&dp.name, &ev);
            m.remove("breakdown");
            println!("{}", serde_json::to_string_pretty(&m).expect("json"));
        }
        Format::Table | Format::Csv => {
            print!("{}", text::verdict(&ev));
            if ev.fit.fits {
                println!("{}", text::timing(&ev));
            }
        }
    }
    Ok(if ev.fit.fits {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
