//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> ExitCode`.

pub mod bench;
pub mod calibrate;
pub mod check_config;
pub mod demo;
pub mod detect;
pub mod gen_cert;
pub mod plot;
pub mod psdk_probe;
pub mod replay;
pub mod serve;
pub mod sim;
pub mod soak;
