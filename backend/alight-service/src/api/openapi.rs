//! `GET /api/openapi.json`: the OpenAPI 3 description, generated from the handlers'
//! annotations and the request/response types.

use super::handlers;
use axum::Json;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
use utoipa::{Modify, OpenApi};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "alight",
        description = "Onboard precision landing on fiducial pads: status, operator control, \
                       video and flight logs."
    ),
    paths(
        handlers::status,
        super::live::upgrade,
        handlers::arm,
        handlers::abort,
        handlers::pads,
        handlers::select_pad,
        super::video::stream,
        handlers::flights,
        handlers::flight,
        handlers::metrics,
        handlers::healthz,
        serve,
    ),
    components(schemas(
        handlers::SelectPad,
        handlers::Accepted,
        handlers::PadList,
        handlers::FlightList,
        handlers::Health,
        crate::pilot::PadSummary,
        crate::recorder::FlightSummary,
        super::ApiError,
    )),
    modifiers(&BearerAuth)
)]
pub struct ApiDoc;

struct BearerAuth;

impl Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(Http::new(HttpAuthScheme::Bearer)),
        );
    }
}

/// This document.
#[utoipa::path(get, path = "/api/openapi.json", tag = "service",
    responses((status = 200, description = "OpenAPI 3 document", body = Object)))]
pub async fn serve() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}
