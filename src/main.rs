//! The `phrit` command-line tool: template, skeleton and posing commands (see `phrit --help`).

mod cli;

use std::path::Path;
use std::process::ExitCode;

use clap::Parser;

/// Mesa's Vulkan device-select layer (loaded implicitly with the Vulkan loader) looks for a
/// Wayland socket under `XDG_RUNTIME_DIR`; without a desktop session that makes libwayland
/// print "XDG_RUNTIME_DIR is invalid" twice before phrit says anything (`phrit pose --gpu`).
/// With no runtime folder there is no display to choose a device by, so the layer is switched
/// off through its own variable, unless the user set it.
fn quiet_vulkan_without_a_session() {
    let session = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).is_dir());
    if !session && std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: called first in `main`, before any thread exists that could read the
        // environment concurrently.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn main() -> ExitCode {
    quiet_vulkan_without_a_session();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::WARN)
        .without_time()
        .init();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, joined.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
