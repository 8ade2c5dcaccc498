//! The layout a recording opens on in the Rerun viewer (a blueprint, sent first with every
//! recording, to a file and to a live viewer alike, and made active at once):
//!
//! ```text
//! ┌──────────────────────────────┬───────────────────────────────┐
//! │ map (2D, north up): the map, │ belief: P(goal) of every goal │
//! │ chair, footprints, goals,    ├───────────────────────────────┤
//! │ laser, planned path, people  │ forward: user and sent (m/s)  │
//! │                              ├───────────────────────────────┤
//! │                              │ turn: user and sent (rad/s)   │
//! ├──────────────────────────────┼───────────────────────────────┤
//! │ events                       │ interventions                 │
//! └──────────────────────────────┴───────────────────────────────┘
//!            timeline: sim_time
//! ```
//!
//! "Sent" is `cmd_safe`, the command that went to the motors. The other series of the
//! recording (assisted commands, velocity, joystick, clearance) stay in it, out of the
//! layout; the viewer's blueprint panel (collapsed, as the selection panel is) adds them to a
//! view. The view names are the constants below: the tests read them back from the file.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// The timeline the viewer opens on.
pub const TIMELINE: &str = "sim_time";

pub const MAP_VIEW: &str = "map";
pub const EVENTS_VIEW: &str = "events";
pub const BELIEF_VIEW: &str = "belief";
pub const FORWARD_VIEW: &str = "forward: user and sent (m/s)";
pub const TURN_VIEW: &str = "turn: user and sent (rad/s)";
pub const INTERVENTIONS_VIEW: &str = "interventions";

/// The review layout (see the module docs).
pub fn review() -> Blueprint {
    let map = Spatial2DView::new(MAP_VIEW)
        .with_origin("/")
        .with_contents(["/world/**"]);
    let events = TextLogView::new(EVENTS_VIEW).with_origin("/events");
    let belief = TimeSeriesView::new(BELIEF_VIEW).with_origin("/belief");
    let forward = TimeSeriesView::new(FORWARD_VIEW)
        .with_origin("/cmd")
        .with_contents(["/cmd/user/v", "/cmd/safe/v"]);
    let turn = TimeSeriesView::new(TURN_VIEW)
        .with_origin("/cmd")
        .with_contents(["/cmd/user/w", "/cmd/safe/w"]);
    let interventions = TimeSeriesView::new(INTERVENTIONS_VIEW)
        .with_origin("/safety")
        .with_contents(["/safety/intervention"]);

    let left = Vertical::new([map.into(), events.into()]).with_row_shares([3.0, 1.0]);
    // two items per container: `rerun rrd print` cuts a longer list of contents short, and
    // the tests read the layout back with it
    let right = Vertical::new([
        Vertical::new([belief.into(), forward.into()]).into(),
        Vertical::new([turn.into(), interventions.into()]).into(),
    ]);
    let root: ContainerLike = Horizontal::new([left.into(), right.into()])
        .with_column_shares([1.3, 1.0])
        .into();
    Blueprint::new(root)
        .with_auto_views(false)
        .with_auto_layout(false)
        .with_time_panel(
            TimePanel::new()
                .with_timeline(TIMELINE)
                .with_state(PanelState::Expanded),
        )
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
}
