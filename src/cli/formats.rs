//! `phrit formats`: the keypoint file formats phrit reads (and writes), with their layouts,
//! joint orders, units, axes and handedness rules.

use anyhow::Result;
use clap::Args;
use phrit::formats::Format;
use serde_json::json;

/// Options of `phrit formats`.
#[derive(Debug, Args)]
pub struct FormatsArgs {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `phrit formats`: every format with its layout, joint order, units, axes and
/// handedness.
pub(super) fn run(a: &FormatsArgs) -> Result<()> {
    if a.json {
        let list: Vec<_> = Format::ALL
            .iter()
            .map(|f| {
                let i = f.info();
                json!({
                    "name": i.name,
                    "title": i.title,
                    "layout": i.layout,
                    "order": i.order,
                    "units": i.units,
                    "axes": i.axes,
                    "handedness": i.handedness,
                    "variants": i.variants,
                    "writable": i.writable,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    for f in Format::ALL {
        let i = f.info();
        println!(
            "{:<10} {}{}",
            i.name,
            i.title,
            if i.writable { " (read and write)" } else { "" }
        );
        for (key, value) in [
            ("layout", i.layout),
            ("order", i.order),
            ("units", i.units),
            ("axes", i.axes),
            ("hands", i.handedness),
            ("variants", i.variants),
        ] {
            println!("  {key:<9} {value}");
        }
    }
    println!("\n`--format NAME` forces one; otherwise the format is detected from the content.");
    Ok(())
}
