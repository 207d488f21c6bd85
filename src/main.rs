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

/// Output piped into a reader that stops early (`phrit formats | head -1`) ends phrit quietly,
/// as other command-line tools end: `println!` panics once stdout's pipe is closed (Rust
/// ignores SIGPIPE), so that one panic exits with the shell's broken-pipe status (141) instead
/// of a backtrace. Every other panic is reported as before. (SIGPIPE itself stays ignored, so
/// a broken pipe to a child process, such as ffmpeg's, is still an error phrit reports.)
fn quiet_on_closed_stdout() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") {
            std::process::exit(141);
        }
        report(info);
    }));
}

fn main() -> ExitCode {
    quiet_vulkan_without_a_session();
    quiet_on_closed_stdout();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_max_level(tracing::Level::WARN)
        .without_time()
        .init();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, joined; a cause that the error before it
            // already quotes (a message that includes its source) is said once.
            let mut msg = String::new();
            for cause in e.chain() {
                let text = cause.to_string().replace('\n', " ");
                if msg.ends_with(&text) {
                    continue;
                }
                if !msg.is_empty() {
                    msg.push_str(": ");
                }
                msg.push_str(&text);
            }
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
