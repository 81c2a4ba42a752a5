//! `bearing`: the command-line client; all of it is in [`bearing::cli`].

fn main() -> std::process::ExitCode {
    bearing::cli::main()
}
