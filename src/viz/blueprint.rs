//! The layout as one Rerun blueprint — the reference experiment's four windows plus tab 5, the frames
//! in 3D — the same for every sink (saved `.rrd`, native viewer, web viewer) and for the `.rbl` file.
//!
//! rerun 0.36's high-level blueprint API cannot set view properties, and without a visible time
//! range a 2D view shows only the latest path segment. So the blueprint archetypes are logged
//! directly into a blueprint store, exactly where the SDK itself writes them: `container/<id>`,
//! `view/<id>`, `view/<id>/ViewContents`, `view/<id>/<Property>`, the per-entity override base
//! `view/<id>/ViewContents/overrides/<entity>/visualizers`, `time_panel` and `viewport`.
//! Every id is fixed, so the generated layout is reproducible (and checked against the committed
//! `blueprints/four_windows.rbl`).

use super::paths::{self, APP_ID, PerTrack, TIMELINE_SIM_TIME, TIMELINE_STEP, Track};
use super::scenery::Rect;
use rerun::blueprint::components::{
    ActiveTab, ColumnShare, ContainerKind, Corner2D, Eye3DKind, IncludedContent, PanelState,
    PlayState, QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use rerun::external::re_log_types::{BlueprintActivationCommand, EntityPath, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, LineGrid3D, PanelBlueprint, PlotLegend, ScalarAxis,
    TimeAxis, TimePanelBlueprint, ViewBlueprint, ViewContents, ViewportBlueprint,
    VisibleTimeRanges, VisualBounds2D,
};
use rerun::external::re_sdk_types::components::{Name, Visible};
use rerun::external::re_sdk_types::datatypes::{
    self as dt, Bool, Float32, TimeRange, TimeRangeBoundary,
};
use rerun::{RecordingStream, RecordingStreamBuilder};
use uuid::Uuid;

/// Tab titles, in order.
pub const TAB_NAMES: [&str; 5] = [
    "1 ODO vs GT",
    "2 Error",
    "3 Experiments",
    "4 Overlay",
    "5 Frames",
];

/// The blueprint store's id: fixed, so every sink and the `.rbl` carry the same layout.
const BLUEPRINT_ID: &str = "odolab-four-windows";

/// A fixed, valid (version 4 layout) uuid per container and view.
const fn id(n: u128) -> Uuid {
    Uuid::from_u128(0x0d01_ab00_0000_4000_8000_0000_0000_0000 | n)
}

/// What the layout can know of a run in advance, to frame its views; the default frames nothing
/// (the committed `.rbl`, which serves every run).
#[derive(Debug, Clone, Copy, Default)]
pub struct Framing<'a> {
    /// Where each track can go (see [`super::scenery`]): the 2D views' bounds.
    pub tracks: Option<&'a PerTrack<Rect>>,
    /// Every predicted E3 − E2 = (R − I)·t of the run (one per set of parameters): the range of
    /// its plot, so its flat lines sit inside the plot instead of on its top and bottom edges.
    pub offsets: &'a [glam::DVec2],
    /// `--compare`: a fifth tab, every integrator × input over GT.
    pub compare: bool,
    /// `check`/`watch`: a tab for the student's estimate against the reference and GT.
    pub check: bool,
}

/// The plotted range for the E3 − E2 series (x and y of every offset), with a margin; None
/// without offsets.
fn offset_axis(offsets: &[glam::DVec2]) -> Option<[f64; 2]> {
    let values = || offsets.iter().flat_map(|o| [o.x, o.y]);
    let lo = values().reduce(f64::min)?;
    let hi = values().reduce(f64::max)?;
    let pad = (0.15 * (hi - lo)).max(0.5);
    Some([lo - pad, hi + pad])
}

/// What kind of view, with what only that kind needs.
#[derive(Debug, Clone, PartialEq)]
pub enum ViewKind {
    /// Scalars over time; `offset_axis`: the E3 − E2 plot, framed around (R − I)·t.
    TimeSeries { offset_axis: bool },
    /// A top view of these tracks' paths (and their markers), framed to hold the tracks in
    /// `frame`.
    Spatial2D {
        tracks: Vec<Track>,
        frame: Vec<Track>,
    },
    /// A 3D view of the frames (tab 5): a floor grid, the camera following `track` (an entity
    /// path), and whole-history `paths`.
    Spatial3D {
        track: &'static str,
        paths: Vec<&'static str>,
    },
    /// Markdown text.
    Text,
    /// Text log entries on the timeline (the checked program's output).
    TextLog,
}

impl ViewKind {
    /// Rerun's name for the view class.
    pub fn class(&self) -> &'static str {
        match self {
            ViewKind::TimeSeries { .. } => "TimeSeries",
            ViewKind::Spatial2D { .. } => "2D",
            ViewKind::Spatial3D { .. } => "3D",
            ViewKind::Text => "TextDocument",
            ViewKind::TextLog => "TextLog",
        }
    }
}

/// What a view shows and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSpec {
    pub id: Uuid,
    pub kind: ViewKind,
    pub name: &'static str,
    /// Entity query expressions, e.g. `+ /world/odo/**`.
    pub contents: Vec<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Container {
        id: Uuid,
        kind: ContainerKind,
        name: &'static str,
        /// Relative sizes of the children (columns of a Horizontal, rows of a Vertical).
        shares: Vec<f32>,
        children: Vec<Node>,
        /// Index of the child shown first (Tabs only).
        active: usize,
    },
    View(ViewSpec),
}

impl Node {
    fn path(&self) -> String {
        match self {
            Node::Container { id, .. } => format!("container/{id}"),
            Node::View(v) => format!("view/{}", v.id),
        }
    }

    /// Every view below (and including) this node, depth first.
    pub fn views(&self) -> Vec<&ViewSpec> {
        match self {
            Node::View(v) => vec![v],
            Node::Container { children, .. } => children.iter().flat_map(Node::views).collect(),
        }
    }
}

fn include(paths: &[&str]) -> Vec<String> {
    paths.iter().map(|p| format!("+ /{p}/**")).collect()
}

fn series(n: u128, name: &'static str, paths: &[&str]) -> Node {
    Node::View(ViewSpec {
        id: id(n),
        kind: ViewKind::TimeSeries { offset_axis: false },
        name,
        contents: include(paths),
    })
}

/// A 2D view of some tracks over the arena's outlines, {0}'s and the world's axes and the grid,
/// framed to hold the tracks in `frame`.
fn xy(n: u128, name: &'static str, tracks: &[Track], frame: &[Track]) -> Node {
    let grid = grid_of(frame);
    let roots: Vec<&str> = [paths::ARENA, paths::REFERENCE, grid]
        .into_iter()
        .chain(tracks.iter().map(|t| t.root()))
        .collect();
    Node::View(ViewSpec {
        id: id(n),
        kind: ViewKind::Spatial2D {
            tracks: tracks.to_vec(),
            frame: frame.to_vec(),
        },
        name,
        contents: include(&roots),
    })
}

/// The grid a view framing these tracks shows: the fine one around GT and ODO, the one of the
/// whole scene once E1–E3 are in view.
fn grid_of(frame: &[Track]) -> &'static str {
    if frame.iter().all(|t| matches!(t, Track::Gt | Track::Odo)) {
        paths::GRID_NEAR
    } else {
        paths::GRID_FAR
    }
}

/// Adds more entities (an arrow, the lesson's vectors) to a 2D view.
fn with(mut node: Node, extra: &[&str]) -> Node {
    if let Node::View(v) = &mut node {
        v.contents.extend(include(extra));
    }
    node
}

fn container(
    n: u128,
    kind: ContainerKind,
    name: &'static str,
    shares: &[f32],
    children: Vec<Node>,
) -> Node {
    Node::Container {
        id: id(n),
        kind,
        name,
        shares: shares.to_vec(),
        children,
        active: 0,
    }
}

/// Tab 1: x, y, yaw over time next to the XY paths of GT and ODO.
fn tab_odo_vs_gt() -> Node {
    use ContainerKind::{Horizontal, Vertical};
    container(
        10,
        Horizontal,
        TAB_NAMES[0],
        &[1.0, 1.0],
        vec![
            container(
                11,
                Vertical,
                "x, y, yaw over time",
                &[],
                vec![
                    series(12, "x(t): ODO vs GT [m]", &["plots/x"]),
                    series(13, "y(t): ODO vs GT [m]", &["plots/y"]),
                    series(
                        14,
                        "yaw(t): ODO vs GT, continuous (no jump at ±180°) [deg]",
                        &["plots/yaw_unwrapped"],
                    ),
                    series(
                        16,
                        "yaw(t) wrapped to [−180°, 180°), as the reference prints it [deg]",
                        &["plots/yaw"],
                    ),
                ],
            ),
            xy(
                15,
                "XY path: ODO vs GT, in the initial frame {0} [m]",
                &[Track::Gt, Track::Odo],
                &[Track::Gt, Track::Odo],
            ),
        ],
    )
}

/// Tab 2: the three error series.
fn tab_error() -> Node {
    container(
        20,
        ContainerKind::Vertical,
        TAB_NAMES[1],
        &[],
        vec![
            series(21, "e_x = x_odo − x_gt [m]", &[paths::ERROR_X]),
            series(22, "e_y = y_odo − y_gt [m]", &[paths::ERROR_Y]),
            series(
                23,
                "e_yaw = wrap(yaw_odo − yaw_gt) [deg]",
                &[paths::ERROR_YAW],
            ),
            // The standard metrics, live: the summary's APE pose by pose, and its RPE rmse.
            container(
                24,
                ContainerKind::Horizontal,
                "standard metrics (evo's definitions)",
                &[],
                vec![
                    series(25, "APE now: ‖p_odo − p_gt‖ [m]", &[paths::APE_NOW]),
                    series(
                        26,
                        "RPE rmse so far, delta 1 frame [m]",
                        &[paths::RPE_RUNNING],
                    ),
                ],
            ),
        ],
    )
}

/// What the three panels of tab 3 frame: all of them the same, so E2 and E3 sit where they are
/// relative to each other and to the origin.
const EXPERIMENT_FRAME: [Track; 4] = [Track::Odo, Track::E1, Track::E2, Track::E3];

/// Tab 3: E1, E2, E3 over ODO at one common scale, with t, R·t and (R − I)·t; the E3 − E2 plot.
fn tab_experiments() -> Node {
    use ContainerKind::{Horizontal, Vertical};
    container(
        30,
        Vertical,
        TAB_NAMES[2],
        &[3.0, 1.0],
        vec![
            container(
                31,
                Horizontal,
                "E1, E2, E3 over ODO",
                &[],
                vec![
                    xy(
                        32,
                        "E1 = R·p over ODO, frame {0} [m]",
                        &[Track::Odo, Track::E1],
                        &EXPERIMENT_FRAME,
                    ),
                    with(
                        xy(
                            33,
                            "E2 = T·R·p over ODO, frame {0} [m]",
                            &[Track::Odo, Track::E2],
                            &EXPERIMENT_FRAME,
                        ),
                        &[paths::VECTOR_T],
                    ),
                    with(
                        xy(
                            34,
                            "E3 = R·T·p over ODO, frame {0} [m]",
                            &[Track::Odo, Track::E3],
                            &EXPERIMENT_FRAME,
                        ),
                        &[paths::VECTOR_T, paths::VECTOR_RT, paths::VECTOR_R_MINUS_I_T],
                    ),
                ],
            ),
            Node::View(ViewSpec {
                id: id(35),
                kind: ViewKind::TimeSeries { offset_axis: true },
                name: "E3 − E2 at every point: the constant (R − I)·t [m]",
                contents: include(&[paths::OFFSET]),
            }),
        ],
    )
}

/// Tab 4: every path together; beside it the experiment's text, the run summary (at the end of
/// the run) and the wheel speeds, each in a view of its own so that the text needs no scrolling
/// at 1600×1000.
fn tab_overlay() -> Node {
    use ContainerKind::{Horizontal, Vertical};
    container(
        40,
        Horizontal,
        TAB_NAMES[3],
        &[3.0, 2.0],
        vec![
            with(
                xy(
                    41,
                    "Overlay: GT, ODO, E1, E2, E3, in the initial frame {0} [m]",
                    &Track::ALL,
                    &Track::ALL,
                ),
                &[paths::OFFSET_ARROW],
            ),
            container(
                42,
                Vertical,
                "about this run",
                &[4.0, 3.6],
                vec![
                    Node::View(ViewSpec {
                        id: id(43),
                        kind: ViewKind::Text,
                        name: "The experiment",
                        contents: include(&[paths::EXPERIMENT_DOC]),
                    }),
                    container(
                        46,
                        Horizontal,
                        "summary and wheels",
                        &[1.8, 1.0],
                        vec![
                            Node::View(ViewSpec {
                                id: id(45),
                                kind: ViewKind::Text,
                                name: "Run summary",
                                contents: include(&[paths::EXPERIMENT_SUMMARY]),
                            }),
                            series(44, "wheel speeds [rad/s]", &["wheels"]),
                        ],
                    ),
                ],
            ),
        ],
    )
}

/// Tab 5: the frames in 3D (world, {0}, GT base {B}, ODO base, the two chains), following the
/// robot.
fn tab_frames() -> Node {
    container(
        50,
        ContainerKind::Horizontal,
        TAB_NAMES[4],
        &[3.0, 1.0],
        vec![
            Node::View(ViewSpec {
                id: id(51),
                kind: ViewKind::Spatial3D {
                    track: paths::FRAMES_GT_BASE,
                    paths: vec![paths::FRAMES_PATH_GT, paths::FRAMES_PATH_ODO],
                },
                name: "Frames: world W, {0}, GT base {B}, ODO base; {0}·T·R·p (E2), {0}·R·T·p (E3)",
                contents: include(&[paths::FRAMES]),
            }),
            Node::View(ViewSpec {
                id: id(52),
                kind: ViewKind::Text,
                name: "The frames",
                contents: include(&[paths::FRAMES_DOC]),
            }),
        ],
    )
}

/// The windows: the root Tabs container, opening on tab `active_tab` (0-based).
pub fn four_windows(active_tab: usize) -> Node {
    let mut root = container(
        1,
        ContainerKind::Tabs,
        "odolab",
        &[],
        vec![
            tab_odo_vs_gt(),
            tab_error(),
            tab_experiments(),
            tab_overlay(),
            tab_frames(),
        ],
    );
    if let Node::Container { active, .. } = &mut root {
        *active = active_tab.min(TAB_NAMES.len() - 1);
    }
    root
}

/// The Compare tab's 2D view. (Ids are unique across the layout: the tabs count in tens, 60s
/// for Compare.)
const COMPARE_XY: u128 = 61;

/// `--compare`'s tab: every integrator × input's path over GT, and each one's APE over time.
fn compare_tab() -> Node {
    use ContainerKind::Horizontal;
    container(
        60,
        Horizontal,
        "Compare",
        &[1.0, 1.0],
        vec![
            // Framed as tab 1's XY view, with its grid, axes and start.
            with(
                xy(
                    COMPARE_XY,
                    "every integrator × input over GT, in the initial frame {0} [m]",
                    &[Track::Gt],
                    &[Track::Gt, Track::Odo],
                ),
                &[super::compare::COMPARE_WORLD],
            ),
            series(
                62,
                "APE of each integrator × input [m]",
                &[super::compare::COMPARE_PLOTS],
            ),
        ],
    )
}

/// The Check tab's 2D views. (Ids in the 70s.)
const CHECK_XY: u128 = 71;
const CHECK_EXPERIMENTS_XY: u128 = 72;

/// The Check tab's title.
pub const CHECK_TAB_NAME: &str = "6 Check: yours";

/// `check`'s tab, made for the comparison: your published track over the reference odometry
/// (ODO, from the same wheel readings) and GT; your difference from the reference
/// (implementation error) and your error against GT; E1–E3 as you published them over the
/// correct ones; the diagnosis and your program's output.
fn check_tab() -> Node {
    use super::check as c;
    use ContainerKind::{Horizontal, Vertical};
    container(
        70,
        Horizontal,
        CHECK_TAB_NAME,
        &[3.0, 2.0],
        vec![
            container(
                77,
                Vertical,
                "your track",
                &[2.0, 1.0],
                vec![
                    with(
                        xy(
                            CHECK_XY,
                            "yours (magenta) over the reference ODO (same readings) and GT, frame {0} [m]",
                            &[Track::Gt, Track::Odo],
                            &[Track::Gt, Track::Odo],
                        ),
                        &[c::YOURS_ROOT],
                    ),
                    with(
                        xy(
                            CHECK_EXPERIMENTS_XY,
                            "E1, E2, E3 as you published them (magenta) over the correct ones from your path [m]",
                            &[],
                            &EXPERIMENT_FRAME,
                        ),
                        &[c::YOURS_EXPERIMENTS],
                    ),
                ],
            ),
            container(
                78,
                Vertical,
                "how yours compares",
                &[1.0, 1.0, 1.7, 1.0],
                vec![
                    container(
                        79,
                        Horizontal,
                        "implementation error",
                        &[],
                        vec![
                            series(
                                73,
                                "yours − reference ODO (same readings): position [m]",
                                &[c::YOURS_DEVIATION],
                            ),
                            series(
                                80,
                                "yours − reference ODO: heading [deg]",
                                &[c::YOURS_YAW_DEVIATION],
                            ),
                        ],
                    ),
                    series(
                        74,
                        "against GT (APE): yours and the reference ODO [m]",
                        &[c::YOURS_APE, c::REFERENCE_APE],
                    ),
                    Node::View(ViewSpec {
                        id: id(75),
                        kind: ViewKind::Text,
                        name: "Diagnosis and verdict",
                        contents: include(&[c::DIAGNOSIS]),
                    }),
                    Node::View(ViewSpec {
                        id: id(76),
                        kind: ViewKind::TextLog,
                        name: "Your program's output",
                        contents: include(&[c::PROGRAM_LOG]),
                    }),
                ],
            ),
        ],
    )
}

/// "Whole history up to the time cursor", on each timeline (a range applies only on the
/// timeline it names).
fn whole_history() -> VisibleTimeRanges {
    let range = TimeRange {
        start: TimeRangeBoundary::Infinite,
        end: TimeRangeBoundary::AT_CURSOR,
    };
    VisibleTimeRanges::new([TIMELINE_SIM_TIME, TIMELINE_STEP].map(|timeline| {
        dt::VisibleTimeRange {
            timeline: timeline.into(),
            range,
        }
    }))
}

/// The rectangle a 2D view frames, in view coordinates (the world is mirrored in y for display,
/// see `style::log_styling`).
fn visual_bounds(tracks: &[Track], bounds: &PerTrack<Rect>) -> Option<VisualBounds2D> {
    let rect = tracks.iter().map(|&t| bounds[t]).reduce(Rect::union)?;
    Some(VisualBounds2D::new(
        rerun::blueprint::components::VisualBounds2D(dt::Range2D {
            x_range: [rect.min.x, rect.max.x].into(),
            y_range: [-rect.max.y, -rect.min.y].into(),
        }),
    ))
}

fn log_node(rec: &RecordingStream, node: &Node, framing: Framing<'_>) -> anyhow::Result<()> {
    match node {
        Node::Container {
            kind,
            name,
            shares,
            children,
            active,
            ..
        } => {
            for child in children {
                log_node(rec, child, framing)?;
            }
            let mut arch = ContainerBlueprint::new(*kind)
                .with_display_name(Name((*name).into()))
                .with_contents(
                    children
                        .iter()
                        .map(|c| IncludedContent(c.path().as_str().into())),
                );
            match kind {
                ContainerKind::Horizontal if !shares.is_empty() => {
                    arch = arch.with_col_shares(shares.iter().map(|&s| ColumnShare(Float32(s))));
                }
                ContainerKind::Vertical if !shares.is_empty() => {
                    arch = arch.with_row_shares(shares.iter().map(|&s| RowShare(Float32(s))));
                }
                ContainerKind::Tabs => {
                    let shown = children.get(*active).map(Node::path).unwrap_or_default();
                    arch = arch.with_active_tab(ActiveTab(dt::EntityPath::from(shown.as_str())));
                }
                _ => {}
            }
            rec.log(node.path(), &arch)?;
        }
        Node::View(v) => {
            let base = node.path();
            rec.log(
                format!("{base}/ViewContents"),
                &ViewContents::new(
                    v.contents
                        .iter()
                        .map(|q| QueryExpression(q.as_str().into())),
                ),
            )?;
            rec.log(
                base.as_str(),
                &ViewBlueprint::new(ViewClass(v.kind.class().into()))
                    .with_display_name(Name(v.name.into()))
                    .with_space_origin("/"),
            )?;
            match &v.kind {
                ViewKind::TimeSeries {
                    offset_axis: frames_offset,
                } => {
                    rec.log(
                        format!("{base}/PlotLegend"),
                        &PlotLegend::new()
                            .with_corner(Corner2D::LeftTop)
                            .with_visible(Visible(Bool(true))),
                    )?;
                    // The whole run on the time axis (the viewer would otherwise follow the
                    // cursor with a window of the last minute or so).
                    rec.log(
                        format!("{base}/TimeAxis"),
                        &TimeAxis::new().with_view_range(TimeRange {
                            start: TimeRangeBoundary::Infinite,
                            end: TimeRangeBoundary::Infinite,
                        }),
                    )?;
                    if *frames_offset {
                        log_framing(rec, v, framing)?;
                    }
                }
                ViewKind::Spatial2D { tracks, .. } => {
                    log_framing(rec, v, framing)?;
                    // The paths show their whole history; everything else keeps the view's
                    // default, "latest at the cursor": exactly one pose marker per track (and
                    // one E2 → E3 arrow) at any cursor position, whatever the step, and also in
                    // a live viewer whose cursor runs ahead of an entity's latest batch.
                    // So does ODO's uncertainty trail (one ellipse per row, every 2 m).
                    let trail = tracks
                        .contains(&Track::Odo)
                        .then_some(super::paths::UNCERTAINTY_TRAIL);
                    for path in tracks.iter().map(|t| t.path()).chain(trail) {
                        rec.log(
                            ViewContents::blueprint_base_visualizer_path_for_entity(
                                v.id,
                                &EntityPath::from(path),
                            ),
                            &whole_history(),
                        )?;
                    }
                }
                ViewKind::Spatial3D { track, paths } => {
                    rec.log(
                        format!("{base}/LineGrid3D"),
                        &LineGrid3D::new()
                            .with_visible(Visible(Bool(true)))
                            .with_spacing(1.0),
                    )?;
                    rec.log(
                        format!("{base}/EyeControls3D"),
                        &EyeControls3D::new()
                            .with_kind(Eye3DKind::Orbital)
                            .with_position([-4.5, -4.5, 4.0])
                            .with_look_target([0.0, 0.0, 0.0])
                            .with_tracking_entity(format!("/{track}").as_str()),
                    )?;
                    for path in paths {
                        rec.log(
                            ViewContents::blueprint_base_visualizer_path_for_entity(
                                v.id,
                                &EntityPath::from(*path),
                            ),
                            &whole_history(),
                        )?;
                    }
                }
                ViewKind::Text | ViewKind::TextLog => {}
            }
        }
    }
    Ok(())
}

/// What of a view depends on the run's data: a 2D view's bounds, the E3 − E2 plot's range.
fn log_framing(rec: &RecordingStream, v: &ViewSpec, framing: Framing<'_>) -> anyhow::Result<()> {
    let base = format!("view/{}", v.id);
    match &v.kind {
        ViewKind::TimeSeries { offset_axis: true } => {
            if let Some(range) = offset_axis(framing.offsets) {
                rec.log(
                    format!("{base}/ScalarAxis"),
                    &ScalarAxis::new().with_range(range),
                )?;
            }
        }
        ViewKind::Spatial2D { frame, .. } => {
            if let Some(vb) = framing.tracks.and_then(|b| visual_bounds(frame, b)) {
                rec.log(format!("{base}/VisualBounds2D"), &vb)?;
            }
        }
        ViewKind::TimeSeries { offset_axis: false }
        | ViewKind::Spatial3D { .. }
        | ViewKind::Text
        | ViewKind::TextLog => {}
    }
    Ok(())
}

/// A blueprint stream for the layout's store: the same id, so what is logged into it goes into
/// the layout a viewer already shows.
fn layout_stream() -> anyhow::Result<(RecordingStream, rerun::sink::MemorySinkStorage)> {
    layout_stream_of(APP_ID, BLUEPRINT_ID)
}

/// A blueprint stream of application `app_id` (a layout applies to its application's
/// recordings only).
fn layout_stream_of(
    app_id: &'static str,
    blueprint_id: &str,
) -> anyhow::Result<(RecordingStream, rerun::sink::MemorySinkStorage)> {
    let (rec, storage) = RecordingStreamBuilder::new(app_id)
        .recording_id(blueprint_id)
        .blueprint()
        .memory()?;
    // The viewer identifies blueprint data by this timeline; no wall-clock timelines, so the
    // same layout always encodes to the same content.
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    Ok((rec, storage))
}

/// Re-frames the views of the layout a stream already has (new bounds, a new offset range)
/// without sending the rest again — which would also send the viewer back to the first tab.
pub fn send_framing(rec: &RecordingStream, framing: Framing<'_>) -> anyhow::Result<()> {
    let (layout, storage) = layout_stream()?;
    // Later on the blueprint timeline than the whole layout (at 0), so these values win.
    layout.set_time_sequence("blueprint", 1);
    for v in four_windows(0).views() {
        log_framing(&layout, v, framing)?;
    }
    let msgs = storage.take();
    let blueprint_id = store_id(&msgs)?;
    rec.send_blueprint(
        msgs,
        BlueprintActivationCommand {
            blueprint_id,
            make_active: false,
            make_default: false,
        },
    );
    Ok(())
}

/// The id of the store that blueprint messages belong to.
fn store_id(msgs: &[LogMsg]) -> anyhow::Result<rerun::external::re_log_types::StoreId> {
    msgs.iter()
        .find_map(|m| match m {
            LogMsg::SetStoreInfo(info) => Some(info.info.store_id.clone()),
            _ => None,
        })
        .ok_or_else(|| anyhow::anyhow!("the blueprint stream produced no store info"))
}

/// The blueprint as messages of a blueprint store, and the command that activates it (as the
/// active and the default layout). Opens on tab `active_tab` (0-based; 0 everywhere but in
/// screenshots of the other tabs). With track bounds in `framing` the 2D views frame the whole
/// arena from the start; without, the viewer frames them itself.
pub fn messages(
    active_tab: usize,
    framing: Framing<'_>,
) -> anyhow::Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
    let mut root = four_windows(active_tab);
    if framing.compare
        && let Node::Container {
            children, active, ..
        } = &mut root
    {
        children.push(compare_tab());
        // The tab after the five opens "Compare".
        if active_tab == TAB_NAMES.len() {
            *active = TAB_NAMES.len();
        }
    }
    if framing.check
        && let Node::Container {
            children, active, ..
        } = &mut root
    {
        children.push(check_tab());
        // The tab after the five opens "Check".
        if active_tab >= TAB_NAMES.len() {
            *active = children.len() - 1;
        }
    }
    layout_messages(APP_ID, BLUEPRINT_ID, &root, TIMELINE_SIM_TIME, framing)
}

/// Sends another layout than the four windows (`calibrate`'s lesson) into a recording stream
/// of application `app_id` (the stream's own), under its own blueprint id, with the time panel
/// on `timeline`.
pub fn send_layout(
    rec: &RecordingStream,
    app_id: &'static str,
    blueprint_id: &str,
    root: &Node,
    timeline: &str,
) -> anyhow::Result<()> {
    let (msgs, activation) =
        layout_messages(app_id, blueprint_id, root, timeline, Framing::default())?;
    rec.send_blueprint(msgs, activation);
    Ok(())
}

/// A layout with `root` (a container) as the viewport's root, as blueprint messages and the
/// command that activates it.
fn layout_messages(
    app_id: &'static str,
    blueprint_id: &str,
    root: &Node,
    timeline: &str,
    framing: Framing<'_>,
) -> anyhow::Result<(Vec<LogMsg>, BlueprintActivationCommand)> {
    let (rec, storage) = layout_stream_of(app_id, blueprint_id)?;
    rec.set_time_sequence("blueprint", 0);
    log_node(&rec, root, framing)?;
    if framing.compare {
        // The variants' paths show their whole history, as the tracks' do.
        for i in 0..crate::odometry::VARIANTS.len() {
            rec.log(
                ViewContents::blueprint_base_visualizer_path_for_entity(
                    id(COMPARE_XY),
                    &EntityPath::from(super::compare::path(i)),
                ),
                &whole_history(),
            )?;
        }
    }
    if framing.check {
        // Your path and E1–E3 show their whole history, as the tracks' do.
        let mut paths = vec![(CHECK_XY, super::check::YOURS_PATH.to_owned())];
        for i in 1..=3 {
            for which in ["published", "correct"] {
                paths.push((
                    CHECK_EXPERIMENTS_XY,
                    format!("{}/e{i}/{which}", super::check::YOURS_EXPERIMENTS),
                ));
            }
        }
        for (view, path) in paths {
            rec.log(
                ViewContents::blueprint_base_visualizer_path_for_entity(
                    id(view),
                    &EntityPath::from(path.as_str()),
                ),
                &whole_history(),
            )?;
        }
    }
    // Room for the plots: the side panels start collapsed (one click opens them).
    for panel in ["blueprint_panel", "selection_panel"] {
        rec.log(
            panel,
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
    }
    rec.log(
        "time_panel",
        &TimePanelBlueprint::new()
            .with_state(PanelState::Collapsed)
            .with_timeline(TimelineName(timeline.into()))
            .with_play_state(PlayState::Following),
    )?;
    let Node::Container { id: root_id, .. } = root else {
        anyhow::bail!("a layout's root is a container")
    };
    rec.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer((*root_id).into()))
            .with_auto_layout(false)
            .with_auto_views(false),
    )?;
    let msgs = storage.take();
    let blueprint_id = store_id(&msgs)?;
    let activation = BlueprintActivationCommand {
        blueprint_id,
        make_active: true,
        make_default: true,
    };
    Ok((msgs, activation))
}

/// Sends the blueprint into a recording stream (before any data, so a saved file opens with it).
/// Opens on tab `active_tab` (0-based).
pub fn send(rec: &RecordingStream, active_tab: usize, framing: Framing<'_>) -> anyhow::Result<()> {
    let (msgs, activation) = messages(active_tab, framing)?;
    rec.send_blueprint(msgs, activation);
    Ok(())
}

/// Writes the blueprint as an `.rbl` file that `rerun recording.rrd layout.rbl` applies: the
/// blueprint messages followed by the activation command.
pub fn write_rbl(path: &std::path::Path, active_tab: usize) -> anyhow::Result<()> {
    if active_tab >= TAB_NAMES.len() {
        return Err(crate::error::bad_input(format!(
            "--tab {}: the layout file holds the five tabs (accepted: 1 to {}); Compare is added \
             to a recording by `odolab run --compare`",
            active_tab + 1,
            TAB_NAMES.len()
        )));
    }
    let (msgs, activation) = messages(active_tab, Framing::default())?;
    let sink = rerun::sink::FileSink::new(path)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    for msg in msgs {
        sink.send(msg);
    }
    sink.send(LogMsg::BlueprintActivationCommand(activation));
    sink.flush_blocking(std::time::Duration::from_secs(30))
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    drop(sink);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every container's and view's path below `node`.
    fn paths(node: &Node, out: &mut Vec<String>) {
        out.push(node.path());
        if let Node::Container { children, .. } = node {
            for child in children {
                paths(child, out);
            }
        }
    }

    #[test]
    fn every_container_and_view_has_an_id_of_its_own_with_compare_too() {
        // Two nodes with one id are one entity in the blueprint: the later overwrites the
        // earlier (the Compare tab once took the place of "5 Frames" that way).
        let mut root = four_windows(0);
        if let Node::Container { children, .. } = &mut root {
            children.push(compare_tab());
            children.push(check_tab());
        }
        let mut all = Vec::new();
        paths(&root, &mut all);
        let mut unique = all.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), all.len(), "{all:?}");
    }
}
