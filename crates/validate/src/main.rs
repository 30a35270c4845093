//! `spurgear`: the command-line program (see [`validate::cli`]).

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(validate::cli::main_with(std::env::args_os()))
}
