//! `spurgear`: the command-line program (see [`validate::cli`]).

fn main() -> std::process::ExitCode {
    restore_default_sigpipe();
    std::process::ExitCode::from(validate::cli::main_with(std::env::args_os()))
}

/// The Rust runtime ignores SIGPIPE, so every `println!` into a closed pipe
/// (`spurgear ... | head`) would panic; a command-line filter conventionally
/// dies quietly by the signal instead, whichever subcommand is printing.
#[cfg(unix)]
fn restore_default_sigpipe() {
    // SAFETY: first thing in `main`, before any other thread exists; SIG_DFL is
    // a valid disposition for SIGPIPE and no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn restore_default_sigpipe() {}
