//! What every binary of the fleet does first, in this order.

/// Takes the signals ([`crate::signals`]) before anything else can, then
/// sets up logging and the panic hook for `role` and quiets iceoryx2.
pub fn init(role: &'static str) {
    crate::signals::install();
    crate::logging::init(role);
    shared::services::quiet_iceoryx2_logs();
}
