//! `roadseg-dse fit FILE`: exit 0 if the design fits, 1 listing each violation, 2 on bad input.

use super::Format;
use crate::error::Result;
use crate::evaluate::evaluate;
use crate::report::{json, text};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    point: super::PointArgs,
    /// table or json.
    #[arg(long, value_enum, default_value = "table")]
    format: Format,
}

pub fn run(a: Args) -> Result<ExitCode> {
    let (dp, part) = a.point.load()?;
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
