//! The training-loss plot (View › Training losses): the model's `losses.csv`, parsed once at
//! start-up, drawn as log10 curves at the bottom of the right panel.

use eframe::egui;

/// Column names and rows of a loss log.
type LossTable = (Vec<String>, Vec<Vec<f64>>);

/// The training-loss plot and whether it is shown.
#[derive(Debug, Default)]
pub(super) struct LossWindow {
    /// Whether the plot is shown (View › Training losses).
    pub(super) shown: bool,
    /// The model's loss log (`None`: the model has none, or LBS only).
    losses: Option<LossTable>,
}

impl LossWindow {
    /// A hidden plot of `losses`.
    pub(super) fn new(losses: Option<LossTable>) -> Self {
        LossWindow {
            shown: false,
            losses,
        }
    }

    /// The plot: one line per loss column (the learning rate left out), log10 over steps.
    pub(super) fn ui(&self, ui: &mut egui::Ui) {
        ui.heading("Training losses (log10)");
        let Some((names, rows)) = &self.losses else {
            ui.label("(the model has no loss log)");
            return;
        };
        egui_plot::Plot::new("losses")
            .height(220.0)
            .legend(egui_plot::Legend::default())
            .show(ui, |plot| {
                for (c, name) in names.iter().enumerate().skip(1) {
                    if name == "lr" {
                        continue;
                    }
                    let pts: Vec<[f64; 2]> = rows
                        .iter()
                        .filter(|r| r.len() > c && r[c] > 0.0)
                        .map(|r| [r[0], r[c].log10()])
                        .collect();
                    plot.line(egui_plot::Line::new(name.clone(), pts));
                }
            });
    }
}

/// Parses a `losses.csv` (header row, then numbers) into column names and rows.
pub fn parse_losses(text: &str) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .filter_map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().ok())
                .collect::<Option<Vec<f64>>>()
        })
        .filter(|r| r.len() == names.len())
        .collect();
    (!rows.is_empty()).then_some((names, rows))
}
