//! The entity paths and timelines odolab logs to. They are part of the interface: blueprints,
//! tests and users' own blueprints depend on them (DESIGN.md, "Entity paths").

pub const TIMELINE_SIM_TIME: &str = "sim_time";
pub const TIMELINE_STEP: &str = "step";

/// The application id: recordings and `.rbl` layouts must share it for the layout to apply.
pub const APP_ID: &str = "odolab";

/// `odolab calibrate`'s recordings have an application id of their own: the viewer keeps one
/// layout per application, so a viewer holding a run and a calibration keeps both layouts.
pub const CALIBRATION_APP_ID: &str = "odolab-calibrate";

pub const X_ODO: &str = "plots/x/odo";
pub const X_GT: &str = "plots/x/gt";
pub const Y_ODO: &str = "plots/y/odo";
pub const Y_GT: &str = "plots/y/gt";
pub const YAW_ODO: &str = "plots/yaw/odo";
pub const YAW_GT: &str = "plots/yaw/gt";
/// Yaw without the jump at ±180° (each step adds the wrapped change of heading), degrees, four
/// scalars in one entity like `plots/offset`: ODO, GT, then ODO's ± 3σ_yaw band (ODO + 3σ,
/// ODO − 3σ). A robot that turns past 180° keeps climbing instead of jumping by 360°.
pub const YAW_UNWRAPPED: &str = "plots/yaw_unwrapped";
/// Two flat lines at +180° and −180°, where the wrapped yaw jumps (the plots' own ticks are at
/// multiples of 50 or 100): logged every [`YAW_LIMITS_EVERY`] steps and at the end.
pub const YAW_LIMITS: &str = "plots/yaw/wrap_limits";
pub const YAW_LIMITS_EVERY: u64 = 100;
pub const ERROR_X: &str = "plots/error/x";
pub const ERROR_Y: &str = "plots/error/y";
pub const ERROR_YAW: &str = "plots/error/yaw";
pub const WHEEL_LEFT: &str = "wheels/left";
pub const WHEEL_RIGHT: &str = "wheels/right";

/// The measured E3 − E2 at every step, two scalars (x, y) in metres: flat lines at (R − I)·t.
pub const OFFSET: &str = "plots/offset";

/// The current E3 − E2 as an arrow from the E2 pose to the E3 pose, every step: it keeps the same
/// length and direction all run long, (R − I)·t.
pub const OFFSET_ARROW: &str = "world/e3_minus_e2";

/// The current APE (translation), ‖p_odo − p_gt‖ in metres, every step (`ape_trans` of the
/// summary, pose by pose).
pub const APE_NOW: &str = "plots/ape";
/// The RPE translation rmse (delta = 1 frame) over the run so far, metres, every step: at the
/// last step it is the summary's `rpe_trans_rmse_m`.
pub const RPE_RUNNING: &str = "plots/rpe";

/// The raw measurement of every step, six scalars: sim time t (s), wheel joint angles θ_l, θ_r
/// (rad), the world GT pose x, y (m), yaw (rad) — with `wheels/left` and `wheels/right` (ω_l,
/// ω_r in rad/s, the same values) what the simulator gave (`sim::Sample`). Replay and export
/// compute the run again from these. (Format 1 recordings had ω_l, ω_r here too, as the 2nd and
/// 3rd of eight.)
pub const RAW_SAMPLE: &str = "raw/sample";
/// Four scalars, at the first step and at each step where one changes (a restart, a change of
/// parameters): the segment (0, then +1 at each restart), and the ROT_DEG (deg), TX, TY (m) the
/// steps from then on were computed with. A step's state is the latest row at or before it.
pub const RAW_RUN: &str = "raw/run";
/// Static, six scalars: the geometry odometry used, R_l, R_r, L_half (m), then what the
/// simulator reported, R, L_half (m), dt (s).
pub const RAW_GEOMETRY: &str = "raw/geometry";
/// Static text, JSON: `{"format": 1, "odolab_version", "integrator", "input", "source"}`.
pub const RAW_SETTINGS: &str = "raw/settings";

/// The static experiment description (markdown).
pub const EXPERIMENT_DOC: &str = "experiment/description";
/// Live changes of ROT_DEG, TX, TY: one text log entry each, at the moment of the change.
pub const EXPERIMENT_CHANGES: &str = "experiment/changes";
/// The run summary table, logged at the end of the run (markdown).
pub const EXPERIMENT_SUMMARY: &str = "experiment/summary";

/// Odometry's uncertainty (`viz::uncertainty`): its 1σ and 3σ position ellipses at the current
/// pose (the unit circle and its triple, static, placed by a `Transform3D` every few steps: ODO's
/// position and the map from the unit circle onto the 1σ ellipse), and the faint 3σ ellipses
/// left along the path. The yaw band is part of [`YAW_UNWRAPPED`].
pub const UNCERTAINTY_ELLIPSE: &str = "world/odo/uncertainty/ellipse";
pub const UNCERTAINTY_TRAIL: &str = "world/odo/uncertainty/trail";

/// The root of the planar paths (carries the y-up transform for 2D views).
pub const WORLD: &str = "world";

/// The arena's walls and obstacles in the initial frame (static; built-in simulator only).
pub const ARENA: &str = "world/arena";

/// Drawn in every top view (static, initial frame): where the robot started.
pub const REFERENCE: &str = "world/reference";
pub const START: &str = "world/reference/start";

/// The metric grids (static, replaced when the framing grows): `near` for the views of GT and
/// ODO, `far` for the views that hold E1–E3 too. Each has `lines`, `x_labels`, `y_labels`, and
/// the axes one grid spacing long of {0} at the origin (`initial_axes`: x red, y green) and of
/// the world frame (`world_axes`), and the start marker's label (`start_label`).
pub const GRID_NEAR: &str = "world/grid/near";
pub const GRID_FAR: &str = "world/grid/far";

/// The vectors of the composition lesson, logged at the start and at every parameter change:
/// t from the origin, R·t from the origin, and (R − I)·t from the tip of t to the tip of R·t.
pub const VECTOR_T: &str = "world/vectors/t";
pub const VECTOR_RT: &str = "world/vectors/rt";
pub const VECTOR_R_MINUS_I_T: &str = "world/vectors/r_minus_i_t";

/// Tab 5's frames in 3D, rerun's transform tree (see `frames3d`): the world W (z up), {0} in W,
/// the GT base {B} (with the P3DX model) and the ODO base in {0}, the arena and the paths on
/// the floor, and the two chains {0}·T·R·p (E2) and {0}·R·T·p (E3).
pub const FRAMES: &str = "frames";
pub const FRAMES_INITIAL: &str = "frames/initial";
pub const FRAMES_GT_BASE: &str = "frames/initial/gt_base";
pub const FRAMES_GT_MODEL: &str = "frames/initial/gt_base/model";
pub const FRAMES_ODO_BASE: &str = "frames/initial/odo_base";
pub const FRAMES_ARENA: &str = "frames/initial/arena";
pub const FRAMES_PATH_GT: &str = "frames/initial/paths/gt";
pub const FRAMES_PATH_ODO: &str = "frames/initial/paths/odo";
pub const FRAMES_TR: &str = "frames/initial/t_r";
pub const FRAMES_TR_T: &str = "frames/initial/t_r/T";
pub const FRAMES_TR_R: &str = "frames/initial/t_r/T/R";
pub const FRAMES_TR_P: &str = "frames/initial/t_r/T/R/p";
pub const FRAMES_RT: &str = "frames/initial/r_t";
pub const FRAMES_RT_R: &str = "frames/initial/r_t/R";
pub const FRAMES_RT_T: &str = "frames/initial/r_t/R/T";
pub const FRAMES_RT_P: &str = "frames/initial/r_t/R/T/p";

/// The static text of tab 5: what each triad is (markdown).
pub const FRAMES_DOC: &str = "experiment/frames";

/// The base frames that move with the robot (GT, ODO), and the ends of both chains (at the ODO
/// pose): a transform each every few steps (see `frames3d`).
pub const BASE_FRAMES: [&str; 2] = [FRAMES_GT_BASE, FRAMES_ODO_BASE];
pub const CHAIN_ENDS: [&str; 2] = [FRAMES_TR_P, FRAMES_RT_P];

/// The five planar paths, in drawing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Track {
    Gt,
    Odo,
    E1,
    E2,
    E3,
}

impl Track {
    pub const ALL: [Track; 5] = [Track::Gt, Track::Odo, Track::E1, Track::E2, Track::E3];

    /// `world/<name>/path`: one line segment per step.
    pub fn path(self) -> &'static str {
        match self {
            Track::Gt => "world/gt/path",
            Track::Odo => "world/odo/path",
            Track::E1 => "world/e1/path",
            Track::E2 => "world/e2/path",
            Track::E3 => "world/e3/path",
        }
    }

    /// `world/<name>/pose`: the current pose marker.
    pub fn pose(self) -> &'static str {
        match self {
            Track::Gt => "world/gt/pose",
            Track::Odo => "world/odo/pose",
            Track::E1 => "world/e1/pose",
            Track::E2 => "world/e2/pose",
            Track::E3 => "world/e3/pose",
        }
    }

    /// `world/<name>`: the root of both.
    pub fn root(self) -> &'static str {
        match self {
            Track::Gt => "world/gt",
            Track::Odo => "world/odo",
            Track::E1 => "world/e1",
            Track::E2 => "world/e2",
            Track::E3 => "world/e3",
        }
    }
}

/// One value per track, indexed by [`Track`] (in [`Track::ALL`] order when iterated).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerTrack<T>([T; 5]);

impl<T> PerTrack<T> {
    /// The value of each track, from a function of the track.
    pub fn from_fn(mut f: impl FnMut(Track) -> T) -> Self {
        PerTrack(Track::ALL.map(&mut f))
    }

    /// (track, value) in drawing order.
    pub fn iter(&self) -> impl Iterator<Item = (Track, &T)> {
        Track::ALL.into_iter().zip(&self.0)
    }

    pub fn iter_mut(&mut self) -> impl Iterator<Item = (Track, &mut T)> {
        Track::ALL.into_iter().zip(&mut self.0)
    }

    pub fn map<U>(&self, mut f: impl FnMut(&T) -> U) -> PerTrack<U> {
        PerTrack::from_fn(|t| f(&self[t]))
    }
}

impl<T> std::ops::Index<Track> for PerTrack<T> {
    type Output = T;
    fn index(&self, track: Track) -> &T {
        &self.0[track as usize]
    }
}

impl<T> std::ops::IndexMut<Track> for PerTrack<T> {
    fn index_mut(&mut self, track: Track) -> &mut T {
        &mut self.0[track as usize]
    }
}

/// The scalar series, each an entity of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    XOdo,
    XGt,
    YOdo,
    YGt,
    YawOdo,
    YawGt,
    ErrorX,
    ErrorY,
    ErrorYaw,
    WheelLeft,
    WheelRight,
}

impl Series {
    pub const ALL: [Series; 11] = [
        Series::XOdo,
        Series::XGt,
        Series::YOdo,
        Series::YGt,
        Series::YawOdo,
        Series::YawGt,
        Series::ErrorX,
        Series::ErrorY,
        Series::ErrorYaw,
        Series::WheelLeft,
        Series::WheelRight,
    ];

    pub fn path(self) -> &'static str {
        match self {
            Series::XOdo => X_ODO,
            Series::XGt => X_GT,
            Series::YOdo => Y_ODO,
            Series::YGt => Y_GT,
            Series::YawOdo => YAW_ODO,
            Series::YawGt => YAW_GT,
            Series::ErrorX => ERROR_X,
            Series::ErrorY => ERROR_Y,
            Series::ErrorYaw => ERROR_YAW,
            Series::WheelLeft => WHEEL_LEFT,
            Series::WheelRight => WHEEL_RIGHT,
        }
    }
}

/// Every entity that gets one row per step.
pub fn per_step_entities() -> Vec<&'static str> {
    Series::ALL
        .iter()
        .map(|s| s.path())
        .chain([OFFSET, YAW_UNWRAPPED, APE_NOW, RPE_RUNNING, RAW_SAMPLE])
        .chain(Track::ALL.iter().flat_map(|t| [t.path(), t.pose()]))
        .chain([OFFSET_ARROW])
        .collect()
}
