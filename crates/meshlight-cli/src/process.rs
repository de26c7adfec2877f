//! The process around a command: its start (signals, the environment)
//! and its last line of defence (a panic made an error).

use anyhow::bail;

/// Mesa's Vulkan device-select layer connects to Wayland while it lists the
/// GPUs, and libwayland prints "error: XDG_RUNTIME_DIR is invalid or not
/// set" when there is no session, though nothing failed (twice, for a
/// successful `render --gpu`). Without a Wayland session the layer has
/// nothing to choose by, so it is switched off (`NODEVICE_SELECT=1`),
/// unless the user set that variable.
pub(crate) fn quiet_vulkan_layers() {
    let unset = |v: &str| std::env::var_os(v).is_none();
    if unset("XDG_RUNTIME_DIR") && unset("WAYLAND_DISPLAY") && unset("NODEVICE_SELECT") {
        // SAFETY: the first thing main does, before any thread exists, so
        // nothing reads the environment at the same time.
        #[allow(unsafe_code)]
        unsafe {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    }
}

/// Rust starts with SIGPIPE ignored, so a closed pipe on stdout (`| head`,
/// quitting `less` early) is a write error ("Broken pipe") or a panic in
/// `print!`. A command-line tool ends quietly instead, as cat and grep do:
/// the signal's default action, status 141 in the shell, nothing on
/// stderr. Not for `view`, whose connection to the window system is a
/// socket whose loss the window reports itself.
pub(crate) fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called in main before any other thread exists; it only sets
    // the signal's disposition back to the default.
    #[allow(unsafe_code)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Runs the command; a panic inside it (a bug of meshlight's: no input
/// may cause one) becomes an error that names the file, exit 1, instead
/// of a stack trace and exit 101. The panic's message and place are kept
/// by a hook that prints nothing, and said once, in the error.
pub(crate) fn guarded(subject: &str, f: impl FnOnce() -> anyhow::Result<()>) -> anyhow::Result<()> {
    static PANIC: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    std::panic::set_hook(Box::new(|info| {
        let what = meshlight_pipeline::panic_message(info.payload());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        if let Ok(mut slot) = PANIC.lock() {
            slot.get_or_insert(format!("{what}{at}"));
        }
    }));
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(_) => {
            let what = PANIC
                .lock()
                .ok()
                .and_then(|mut s| s.take())
                .unwrap_or_else(|| "unknown cause".to_owned());
            bail!(
                "{subject}: {}",
                meshlight_pipeline::PipelineError::Internal(what)
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::guarded;

    #[test]
    fn a_panic_in_a_command_is_an_error_naming_the_file() {
        let e = guarded("scan.ply", || panic!("index 9 out of range")).expect_err("a panic");
        let text = format!("{e:#}");
        assert!(text.starts_with("scan.ply: internal error"), "{text}");
        assert!(text.contains("index 9 out of range"), "{text}");
        // The command's own result passes through.
        assert!(guarded("scan.ply", || Ok(())).is_ok());
        let own = guarded("scan.ply", || anyhow::bail!("bad header")).expect_err("its error");
        assert_eq!(own.to_string(), "bad header");
    }
}
