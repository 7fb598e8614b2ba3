//! Logging through `tracing`, filtered by `RUST_LOG` (default: warnings),
//! to stderr so stdout stays for results. A span that the filter lets
//! through is logged when it closes, with the time it took
//! (`RUST_LOG=tick=debug` times each step of the world's tick).

/// Installs the subscriber for a process; `role` names it on every line.
pub fn init(role: &'static str) {
    crate::exit::install_panic_hook(role);
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_span_events(tracing_subscriber::fmt::format::FmtSpan::CLOSE)
        .try_init();
    tracing::debug!(role, "logging ready");
}
