//! The `floquet` binary: the command line of the `floquet` library ([`floquet::run`]).

fn main() -> std::process::ExitCode {
    floquet::run()
}
