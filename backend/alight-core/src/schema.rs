//! OpenAPI schemas (the `schema` feature) of standard types the records carry as serde writes
//! them, for the types of this crate and its dependents that derive `utoipa::ToSchema`.

/// A `std::time::Duration` as serde writes it: whole seconds and the nanoseconds past them.
#[derive(utoipa::ToSchema)]
pub struct Duration {
    pub secs: u64,
    /// Below 1e9.
    pub nanos: u32,
}
