//! Whether the studio can reach a display, and the one-line error when it cannot: checked up
//! front from the environment (Linux: no `DISPLAY`, `WAYLAND_DISPLAY` or `WAYLAND_SOCKET`), and
//! eframe's winit errors about the display mapped to the same line, so that a newcomer on a
//! headless machine does not get a raw winit error with a source path.

use super::StudioError;

/// The error when no display can be reached (`phrit` prints it after `error: `).
pub(super) const NO_DISPLAY: &str = "PHRIT Studio needs a display (no X11 or Wayland session \
    found): run it from a desktop session, under xvfb-run (xvfb-run -a phrit studio), or use the \
    headless commands (phrit pose, phrit skeleton, phrit bench)";

/// Whether the environment names no display server (as winit decides it; always `false` off
/// Linux, where the window system is always there).
pub(super) fn missing() -> bool {
    if cfg!(target_os = "linux") {
        let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
        !(set("DISPLAY") || set("WAYLAND_DISPLAY") || set("WAYLAND_SOCKET"))
    } else {
        false
    }
}

/// eframe's error as the studio's: a winit failure to reach the display is
/// [`StudioError::NoDisplay`], any other error eframe's own.
pub(super) fn explain(e: eframe::Error) -> StudioError {
    match e {
        eframe::Error::Winit(_) | eframe::Error::WinitEventLoop(_)
            if is_display_failure(&e.to_string()) =>
        {
            StudioError::NoDisplay
        }
        other => StudioError::Window(other),
    }
}

/// Whether a winit error's text is about the display connection (no display named, the X
/// server or Wayland compositor unreachable, Xlib missing).
fn is_display_failure(text: &str) -> bool {
    let t = text.to_lowercase();
    ["display", "wayland", "x server", "x11", "xlib"]
        .iter()
        .any(|w| t.contains(w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn winit_display_errors_are_recognised() {
        for text in [
            "winit EventLoopError: os error at /root/.cargo/registry/src/index/winit-0.30.13/src/\
             platform_impl/linux/mod.rs:765: neither WAYLAND_DISPLAY nor WAYLAND_SOCKET nor \
             DISPLAY is set.",
            "winit EventLoopError: os error at x.rs:788: Failed to open connection to X server",
        ] {
            assert!(is_display_failure(text), "{text}");
        }
        assert!(!is_display_failure("winit EventLoopError: exit code 3"));
    }

    #[test]
    fn the_message_is_one_line() {
        assert!(!NO_DISPLAY.contains('\n'));
        assert!(!NO_DISPLAY.contains("  "));
    }
}
