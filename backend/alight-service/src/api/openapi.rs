//! `GET /api/openapi.json`: the OpenAPI 3 description, generated from the handlers'
//! annotations and the request/response types, plus what only the running service knows (the
//! configured pad ids).

use super::{handlers, AppState};
use crate::pilot::PadSummary;
use axum::extract::State;
use axum::Json;
use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityScheme};
use utoipa::openapi::{RefOr, Schema};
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
        handlers::policy,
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
        handlers::PolicySummary,
        handlers::StateTimeouts,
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
pub async fn serve(State(state): State<AppState>) -> Json<utoipa::openapi::OpenApi> {
    Json(document(&state.pads))
}

/// The document for a service with these pads: `PUT /api/pad` admits exactly their ids (any
/// other id is a 422 `unknown_pad`), so a client can tell a valid body from the schema alone.
fn document(pads: &[PadSummary]) -> utoipa::openapi::OpenApi {
    let mut doc = ApiDoc::openapi();
    let id = doc
        .components
        .as_mut()
        .and_then(|c| c.schemas.get_mut("SelectPad"))
        .and_then(|s| match s {
            RefOr::T(Schema::Object(o)) => o.properties.get_mut("id"),
            _ => None,
        });
    // `SelectPad` derives `ToSchema` with a `String` field `id`: always an inline object schema.
    if let Some(RefOr::T(Schema::Object(id))) = id {
        id.enum_values = Some(pads.iter().map(|p| p.id.clone().into()).collect());
        id.examples = pads.iter().take(1).map(|p| p.id.clone().into()).collect();
    }
    doc
}
