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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every `$ref` under `value`, as the component name it points at.
    fn refs(value: &serde_json::Value, out: &mut Vec<String>) {
        match value {
            serde_json::Value::Object(map) => {
                for (key, v) in map {
                    match (key.as_str(), v.as_str()) {
                        ("$ref", Some(r)) => out.push(r.to_string()),
                        _ => refs(v, out),
                    }
                }
            }
            serde_json::Value::Array(items) => items.iter().for_each(|v| refs(v, out)),
            _ => {}
        }
    }

    fn doc() -> serde_json::Value {
        serde_json::to_value(document(&[])).expect("the document serializes")
    }

    #[test]
    fn every_reference_names_a_schema_of_the_document() {
        let doc = doc();
        let mut found = Vec::new();
        refs(&doc, &mut found);
        assert!(found.len() > 20, "few references: {found:?}");
        for r in found {
            let name = r
                .strip_prefix("#/components/schemas/")
                .unwrap_or_else(|| panic!("not a schema reference: {r}"));
            assert!(
                doc["components"]["schemas"][name].is_object(),
                "{r} is not in the document"
            );
        }
    }

    #[test]
    fn the_status_is_the_tick_record_and_the_recorder_fault() {
        let doc = doc();
        let status = &doc["paths"]["/api/status"]["get"]["responses"]["200"]["content"]
            ["application/json"]["schema"];
        assert_eq!(
            status["$ref"], "#/components/schemas/StatusBody",
            "{status}"
        );
        let body = serde_json::to_string(&doc["components"]["schemas"]["StatusBody"]).unwrap();
        assert!(body.contains("#/components/schemas/TickRecord"), "{body}");
        assert!(body.contains("recorder_fault"), "{body}");
        let record = &doc["components"]["schemas"]["TickRecord"];
        let mut required: Vec<&str> = record["required"]
            .as_array()
            .expect("required fields")
            .iter()
            .filter_map(|v| v.as_str())
            .collect();
        required.sort_unstable();
        // The fields that are always there (the options may be null).
        for field in [
            "command", "events", "faults", "mode", "pad", "policy", "time_s", "vehicle",
        ] {
            assert!(
                required.contains(&field),
                "{field} not required: {required:?}"
            );
        }
    }
}
