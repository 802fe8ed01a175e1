//! What happened in a tick as the service tells it (the live feed's `event` messages and each
//! flight log line's `events`): the loop's own events and the service's, the operator's
//! requests as the loop took them and the service stopping. `kind` tells them apart.

use crate::pilot::{AbortReason, ArmRefused};
use alight_autopilot::LoopEvent;
use serde::Serialize;

/// An operator request as the loop took it, in the tick that took it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum OperatorAction {
    /// Arm: accepted, or refused and why.
    Arm {
        accepted: bool,
        reason: Option<ArmRefused>,
    },
    Abort {
        reason: AbortReason,
    },
    SelectPad {
        id: String,
    },
}

/// The service's own events.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ServiceEvent {
    Operator(OperatorAction),
    /// The service is stopping: its last tick, which leaves the aircraft safe.
    Shutdown,
}

/// One event of a tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Event {
    Service(ServiceEvent),
    Loop(LoopEvent),
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn events_keep_their_wire_shapes() {
        let shapes = [
            (
                Event::Service(ServiceEvent::Operator(OperatorAction::Arm {
                    accepted: false,
                    reason: Some(ArmRefused::LinkDown),
                })),
                json!({"kind": "operator", "action": "arm", "accepted": false,
                       "reason": "vehicle not ready: the link to the aircraft is down"}),
            ),
            (
                Event::Service(ServiceEvent::Operator(OperatorAction::Arm {
                    accepted: true,
                    reason: None,
                })),
                json!({"kind": "operator", "action": "arm", "accepted": true, "reason": null}),
            ),
            (
                Event::Service(ServiceEvent::Operator(OperatorAction::Abort {
                    reason: AbortReason::ClientLost,
                })),
                json!({"kind": "operator", "action": "abort", "reason": "client_lost"}),
            ),
            (
                Event::Service(ServiceEvent::Operator(OperatorAction::SelectPad {
                    id: "visual".into(),
                })),
                json!({"kind": "operator", "action": "select_pad", "id": "visual"}),
            ),
            (
                Event::Service(ServiceEvent::Shutdown),
                json!({"kind": "shutdown"}),
            ),
            (
                Event::Loop(LoopEvent::PadSelected {
                    id: "visual".into(),
                }),
                json!({"kind": "pad_selected", "id": "visual"}),
            ),
        ];
        for (event, wire) in shapes {
            assert_eq!(serde_json::to_value(&event).unwrap(), wire, "{event:?}");
        }
    }
}
