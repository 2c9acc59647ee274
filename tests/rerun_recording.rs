//! `odolab run --save` end to end: the `.rrd` it writes, read back with rerun's own decoder.

mod common;

use common::rrd;
use odolab::viz::blueprint::TAB_NAMES;
use odolab::viz::paths::{self, Track};
use rerun::blueprint::components::{ContainerKind, QueryExpression, ViewClass, VisibleTimeRange};
use rerun::components::{LineStrip2D, Name, Position2D, Scalar};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, ViewBlueprint, ViewContents, VisibleTimeRanges,
};
use rerun::{Arrows2D, LineStrips2D, Scalars};
use std::process::Command;

const DURATION_S: f64 = 30.0;
const STEPS: usize = 601; // 30 s at 50 ms, plus the initial state

fn record(args: &[&str]) -> (tempfile::TempDir, rrd::Contents) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let out = Command::new(env!("CARGO_BIN_EXE_odolab"))
        .args([
            "run",
            "--save",
            path.to_str().unwrap(),
            "--duration",
            &DURATION_S.to_string(),
        ])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!(
            "saved the initial state and {} steps to",
            STEPS - 1
        )),
        "{stdout}"
    );
    let contents = rrd::read(&path);
    (dir, contents)
}

#[test]
fn every_entity_has_one_row_per_step() {
    let (_dir, c) = record(&[]);
    let rows = rrd::rows_per_entity(&c.recording);
    for entity in paths::per_step_entities() {
        assert_eq!(
            rows.get(&format!("/{entity}")),
            Some(&STEPS),
            "{entity}: {rows:?}"
        );
    }
    // The markers' entities also hold their labels' places, every 4th step (0, 4, …, 600).
    let labels = rrd::label_rows_per_entity(&c.recording);
    let labelled: Vec<String> = Track::ALL
        .iter()
        .map(|t| t.pose())
        .chain([paths::OFFSET_ARROW])
        .map(|e| format!("/{e}"))
        .collect();
    assert_eq!(
        labels,
        labelled.into_iter().map(|e| (e, 151)).collect(),
        "{labels:?}"
    );
    // Besides, only the experiment tracks' transforms and the lesson's vectors are temporal
    // (one row: no live change), so that a live change of ROT_DEG, TX, TY can replace them;
    // the rest is static.
    // So is the run's state (segment, ROT_DEG, TX, TY), logged when it changes.
    let once: Vec<&str> = [Track::E1, Track::E2, Track::E3]
        .map(|t| t.root())
        .into_iter()
        .chain([
            paths::VECTOR_T,
            paths::VECTOR_RT,
            paths::VECTOR_R_MINUS_I_T,
            paths::RAW_RUN,
        ])
        .collect();
    for entity in &once {
        assert_eq!(rows.get(&format!("/{entity}")), Some(&1), "{rows:?}");
    }
    // The ±180° lines of the yaw plots: a point every 100 steps (0, 100, …, 600), one at the
    // end (step 600 again) and one 3 % of the run later (18 steps), which gives every plot's time
    // axis room after the last step.
    assert_eq!(
        rows.get(&format!("/{}", paths::YAW_LIMITS)),
        Some(&9),
        "{rows:?}"
    );
    // And odometry's ellipses: a transform every ELLIPSE_EVERY steps, and the trail as it
    // grows (a 2 m spacing: a few times in 30 s), a row per ellipse.
    let every = odolab::viz::uncertainty::ELLIPSE_EVERY as usize;
    assert_eq!(
        rows.get(&format!("/{}", paths::UNCERTAINTY_ELLIPSE)),
        Some(&((STEPS - 1) / every + 1)),
        "{rows:?}"
    );
    let trail = rows[&format!("/{}", paths::UNCERTAINTY_TRAIL)];
    assert!((1..10).contains(&trail), "{rows:?}");
    let limits = rrd::by_step::<Scalar>(
        &c.recording,
        paths::YAW_LIMITS,
        Scalars::descriptor_scalars().component,
    );
    assert_eq!(limits.last().unwrap().0, 618);
    // Tab 5: the base frames every 5th step (0, 5, …, 600), the chains' ends and the floor
    // paths every 10th (0, 10, …, 600); the chains' links once (R·T's R twice: its transform and
    // its arrow along t).
    let tab5 = [
        (paths::FRAMES_GT_BASE, 121),
        (paths::FRAMES_ODO_BASE, 121),
        (paths::FRAMES_TR_P, 61),
        (paths::FRAMES_RT_P, 61),
        (paths::FRAMES_PATH_GT, 61),
        (paths::FRAMES_PATH_ODO, 61),
        (paths::FRAMES_TR, 1),
        (paths::FRAMES_TR_T, 1),
        (paths::FRAMES_TR_R, 1),
        (paths::FRAMES_RT_R, 2),
        (paths::FRAMES_RT_T, 1),
    ];
    for (entity, n) in &tab5 {
        assert_eq!(
            rows.get(&format!("/{entity}")),
            Some(n),
            "{entity}: {rows:?}"
        );
    }
    assert_eq!(
        rows.len(),
        // Nothing else is temporal: the per-step entities, the once-logged ones, the yaw lines,
        // the two ellipse entities and tab 5's.
        paths::per_step_entities().len() + once.len() + 3 + tab5.len(),
        "{rows:?}"
    );
}

#[test]
fn e3_minus_e2_is_r_minus_i_times_t_at_every_step_and_gt_starts_at_the_origin() {
    let (_dir, c) = record(&["--rot-deg", "30", "--tx", "1.5", "--ty", "-0.5"]);
    let (s, co) = 30f64.to_radians().sin_cos();
    let want = [(co - 1.0) * 1.5 + s * 0.5, s * 1.5 - (co - 1.0) * 0.5];
    // The f64 series of the measured offset: exact to 1e-9.
    let offset = rrd::by_step::<Scalar>(
        &c.recording,
        paths::OFFSET,
        Scalars::descriptor_scalars().component,
    );
    assert_eq!(offset.len(), STEPS);
    for (step, v) in &offset {
        assert!(
            (v[0].0.0 - want[0]).abs() < 1e-9 && (v[1].0.0 - want[1]).abs() < 1e-9,
            "step {step}: {v:?}"
        );
    }
    // E1, E2, E3 are logged as the odometry path itself, under the transforms R, T·R, R·T of
    // their entities (f32 on the wire): so their drawn E3 − E2 is the same offset to f32
    // precision, at every point.
    let strips = |t: Track| {
        rrd::by_step::<LineStrip2D>(
            &c.recording,
            t.path(),
            LineStrips2D::descriptor_strips().component,
        )
    };
    let (odo, e2, e3) = (strips(Track::Odo), strips(Track::E2), strips(Track::E3));
    assert_eq!((e2.len(), e3.len()), (STEPS, STEPS));
    assert!(
        e2 == odo && e3 == odo,
        "E2 and E3 are logged as the ODO path"
    );
    let transform = |t: Track| {
        let m = rrd::by_step::<rerun::components::TransformMat3x3>(
            &c.recording,
            t.root(),
            rerun::Transform3D::descriptor_mat3x3().component,
        );
        let tr = rrd::by_step::<rerun::components::Translation3D>(
            &c.recording,
            t.root(),
            rerun::Transform3D::descriptor_translation().component,
        );
        assert_eq!(
            (m.len(), tr.len()),
            (1, 1),
            "{t:?}: one transform, at the start"
        );
        let m = m[0].1[0].0.0;
        let tr = tr[0].1[0].0.0;
        move |p: [f32; 2]| {
            // Column-major 3×3, then the translation.
            [
                m[0] * p[0] + m[3] * p[1] + tr[0],
                m[1] * p[0] + m[4] * p[1] + tr[1],
            ]
        }
    };
    let (to_e2, to_e3) = (transform(Track::E2), transform(Track::E3));
    let drawn_e2: Vec<[f32; 2]> = odo
        .iter()
        .map(|(_, s)| to_e2([s[0].0[1].x(), s[0].0[1].y()]))
        .collect();
    for ((step, s), p2) in odo.iter().zip(&drawn_e2) {
        let p = [s[0].0[1].x(), s[0].0[1].y()];
        let p3 = to_e3(p);
        let d = [f64::from(p3[0] - p2[0]), f64::from(p3[1] - p2[1])];
        assert!(
            (d[0] - want[0]).abs() < 1e-5 && (d[1] - want[1]).abs() < 1e-5,
            "step {step}: {d:?}"
        );
    }
    // The E2 → E3 arrow: from the drawn E2 point, the same vector at every step.
    let arrow =
        |component| rrd::by_step::<Position2D>(&c.recording, paths::OFFSET_ARROW, component);
    let origins = arrow(Arrows2D::descriptor_origins().component);
    let vectors = rrd::by_step::<rerun::components::Vector2D>(
        &c.recording,
        paths::OFFSET_ARROW,
        Arrows2D::descriptor_vectors().component,
    );
    assert_eq!((origins.len(), vectors.len()), (STEPS, STEPS));
    for ((step, o), ((_, v), p2)) in origins.iter().zip(vectors.iter().zip(&drawn_e2)) {
        assert!(
            (o[0].x() - p2[0]).abs() < 1e-5 && (o[0].y() - p2[1]).abs() < 1e-5,
            "step {step}: the arrow starts at the E2 point"
        );
        let v = [f64::from(v[0].x()), f64::from(v[0].y())];
        assert!(
            (v[0] - want[0]).abs() < 1e-6 && (v[1] - want[1]).abs() < 1e-6,
            "step {step}: {v:?}"
        );
    }
    // Ground truth starts at (0, 0, 0) in the initial frame, like odometry.
    for entity in [
        paths::X_GT,
        paths::Y_GT,
        paths::YAW_GT,
        paths::X_ODO,
        paths::Y_ODO,
    ] {
        let first = &rrd::by_step::<Scalar>(
            &c.recording,
            entity,
            Scalars::descriptor_scalars().component,
        )[0];
        assert_eq!(first.0, 0);
        assert!(first.1[0].0.0.abs() < 1e-12, "{entity}: {:?}", first.1);
    }
    let gt_pose = rrd::by_step::<Position2D>(
        &c.recording,
        Track::Gt.pose(),
        Arrows2D::descriptor_origins().component,
    );
    assert!(gt_pose[0].1[0].x().abs() < 1e-6 && gt_pose[0].1[0].y().abs() < 1e-6);
    // And it moved: the last pose is metres away.
    let last = gt_pose.last().unwrap().1[0];
    assert!(last.x().hypot(last.y()) > 1.0, "{last:?}");
}

#[test]
fn the_blueprint_has_the_four_tabs_their_views_and_the_visible_time_ranges() {
    let (_dir, c) = record(&[]);
    assert_eq!(c.activations.len(), 1, "one activation command");
    assert!(c.activations[0].make_default && c.activations[0].make_active);
    let entities = rrd::blueprint_entities(&c.blueprint);
    let one = |path: &str, component| one_name(&entities, path, component);
    let (names, active) = tabs(&c);
    assert_eq!(names, TAB_NAMES);
    assert_eq!(
        active, TAB_NAMES[0],
        "a run opens on the first tab by default"
    );

    // Views: class, name, contents.
    let mut views = Vec::new();
    for (path, chunks) in &entities {
        for ch in chunks {
            if let Some(class) = ch
                .iter_component::<ViewClass>(ViewBlueprint::descriptor_class_identifier().component)
                .next()
            {
                let name = one(path, ViewBlueprint::descriptor_display_name().component).unwrap();
                let contents: Vec<String> = rrd::values::<QueryExpression>(
                    &entities[&format!("{path}/ViewContents")],
                    ViewContents::descriptor_query().component,
                )
                .iter()
                .map(|q| q.0.to_string())
                .collect();
                views.push((path.clone(), class[0].0.to_string(), name, contents));
            }
        }
    }
    let find = |name_part: &str| {
        views
            .iter()
            .find(|v| v.2.contains(name_part))
            .unwrap_or_else(|| panic!("no view named like {name_part}: {views:?}"))
    };
    for (name, class, contents) in [
        ("x(t)", "TimeSeries", vec!["+ /plots/x/**"]),
        ("y(t)", "TimeSeries", vec!["+ /plots/y/**"]),
        (
            "yaw(t): ODO vs GT, continuous",
            "TimeSeries",
            vec!["+ /plots/yaw_unwrapped/**"],
        ),
        ("yaw(t) wrapped", "TimeSeries", vec!["+ /plots/yaw/**"]),
        (
            "XY path",
            "2D",
            vec![
                "+ /world/arena/**",
                "+ /world/reference/**",
                "+ /world/grid/near/**",
                "+ /world/gt/**",
                "+ /world/odo/**",
            ],
        ),
        ("e_x", "TimeSeries", vec!["+ /plots/error/x/**"]),
        ("e_y", "TimeSeries", vec!["+ /plots/error/y/**"]),
        ("e_yaw", "TimeSeries", vec!["+ /plots/error/yaw/**"]),
        (
            "E1 = R·p",
            "2D",
            vec![
                "+ /world/arena/**",
                "+ /world/reference/**",
                "+ /world/grid/far/**",
                "+ /world/odo/**",
                "+ /world/e1/**",
            ],
        ),
        (
            "E2 = T·R·p",
            "2D",
            vec![
                "+ /world/arena/**",
                "+ /world/reference/**",
                "+ /world/grid/far/**",
                "+ /world/odo/**",
                "+ /world/e2/**",
                "+ /world/vectors/t/**",
            ],
        ),
        (
            "E3 = R·T·p",
            "2D",
            vec![
                "+ /world/arena/**",
                "+ /world/reference/**",
                "+ /world/grid/far/**",
                "+ /world/odo/**",
                "+ /world/e3/**",
                "+ /world/vectors/t/**",
                "+ /world/vectors/rt/**",
                "+ /world/vectors/r_minus_i_t/**",
            ],
        ),
        (
            "Overlay",
            "2D",
            vec![
                "+ /world/arena/**",
                "+ /world/reference/**",
                "+ /world/grid/far/**",
                "+ /world/gt/**",
                "+ /world/odo/**",
                "+ /world/e1/**",
                "+ /world/e2/**",
                "+ /world/e3/**",
                "+ /world/e3_minus_e2/**",
            ],
        ),
    ] {
        let v = find(name);
        assert_eq!(v.1, class, "{name}");
        assert_eq!(v.3, contents, "{name}");
    }
    // The E3 − E2 plot is framed around (R − I)·t = (−5, −1) with a margin of
    // max(0.15 · 4, 0.5) = 0.6 m, so its flat lines are not drawn on the plot's edges.
    let offset_view = find("E3 − E2 at every point");
    let axis: Vec<rerun::components::Range1D> = rrd::values(
        &entities[&format!("{}/ScalarAxis", offset_view.0)],
        rerun::external::re_sdk_types::blueprint::archetypes::ScalarAxis::descriptor_range()
            .component,
    );
    assert_eq!(axis.len(), 1);
    let [lo, hi] = axis[0].0.0;
    assert!(
        (lo + 5.6).abs() < 1e-12 && (hi + 0.4).abs() < 1e-12,
        "{lo} … {hi}"
    );
    // In every 2D view the paths show their whole history up to the cursor, on both timelines;
    // nothing else has a range of its own, so the pose markers and the E2 → E3 arrow keep the
    // view's default, "latest at the cursor": exactly one of each, at any cursor position and
    // whatever the step (a window of one step missed them in a live viewer).
    let two_d: Vec<_> = views.iter().filter(|v| v.1 == "2D").collect();
    assert_eq!(two_d.len(), 5);
    for v in two_d {
        assert!(
            !entities.contains_key(&format!("{}/VisibleTimeRanges", v.0)),
            "{}: no view-wide range",
            v.2
        );
        let mut overridden: Vec<String> = entities
            .keys()
            .filter_map(|p| p.strip_prefix(&format!("{}/ViewContents/overrides/", v.0)))
            .filter_map(|p| p.strip_suffix("/visualizers"))
            .map(str::to_owned)
            .collect();
        // The view's contents are the arena, the reference frames, a grid and track roots
        // (plus arrows and vectors): each track's path is overridden, and where ODO is shown
        // its uncertainty trail (a row per ellipse), nothing else.
        let roots: Vec<&str> = Track::ALL.iter().map(|t| t.root()).collect();
        let mut tracks: Vec<String> =
            v.3.iter()
                .map(|q| q.trim_start_matches("+ /").trim_end_matches("/**"))
                .filter(|root| roots.contains(root))
                .flat_map(|root| {
                    let trail =
                        (root == Track::Odo.root()).then(|| paths::UNCERTAINTY_TRAIL.to_owned());
                    std::iter::once(format!("{root}/path")).chain(trail)
                })
                .collect();
        tracks.sort();
        overridden.sort();
        assert_eq!(
            overridden, tracks,
            "{}: a whole-history override per path",
            v.2
        );
        for path in &tracks {
            let ranges: Vec<VisibleTimeRange> = rrd::values(
                &entities[&format!("{}/ViewContents/overrides/{path}/visualizers", v.0)],
                VisibleTimeRanges::descriptor_ranges().component,
            );
            let timelines: Vec<String> = ranges.iter().map(|r| r.0.timeline.to_string()).collect();
            assert_eq!(timelines, ["sim_time", "step"], "{path}");
            for r in &ranges {
                assert_eq!(
                    r.0.range.start,
                    rerun::datatypes::TimeRangeBoundary::Infinite,
                    "{path}"
                );
                assert_eq!(
                    r.0.range.end,
                    rerun::datatypes::TimeRangeBoundary::AT_CURSOR,
                    "{path}"
                );
            }
        }
    }
}

/// The first `Name`-like string `component` of the blueprint entity at `path`.
fn one_name(
    entities: &std::collections::BTreeMap<String, Vec<&rerun::log::Chunk>>,
    path: &str,
    component: rerun::ComponentIdentifier,
) -> Option<String> {
    entities.get(path).and_then(|chunks| {
        chunks.iter().find_map(|ch| {
            ch.iter_component::<Name>(component)
                .next()
                .map(|v| v[0].to_string())
        })
    })
}

/// The root Tabs container's tab names in order, and the name of the tab it opens on.
fn tabs(c: &rrd::Contents) -> (Vec<String>, String) {
    let entities = rrd::blueprint_entities(&c.blueprint);
    let mut tabs = None;
    for (path, chunks) in &entities {
        for ch in chunks {
            let kinds: Vec<ContainerKind> = ch
                .iter_component::<ContainerKind>(
                    ContainerBlueprint::descriptor_container_kind().component,
                )
                .flat_map(|v| v.to_vec())
                .collect();
            if kinds == [ContainerKind::Tabs] {
                tabs = Some(path.clone());
            }
        }
    }
    let tabs = tabs.expect("a Tabs container");
    let display_name = |child: &str| {
        one_name(
            &entities,
            &format!("/{}", child.trim_start_matches('/')),
            ContainerBlueprint::descriptor_display_name().component,
        )
        .unwrap()
    };
    let names = rrd::values::<rerun::blueprint::components::IncludedContent>(
        &entities[&tabs],
        ContainerBlueprint::descriptor_contents().component,
    )
    .iter()
    .map(|ic| display_name(&ic.0))
    .collect();
    let active = rrd::values::<rerun::blueprint::components::ActiveTab>(
        &entities[&tabs],
        ContainerBlueprint::descriptor_active_tab().component,
    );
    let active = display_name(&active.last().expect("an active tab").0);
    (names, active)
}

#[test]
fn compare_adds_its_tab_after_the_five_and_tab_6_opens_it() {
    let (_dir, c) = record(&["--compare", "--tab", "6"]);
    let mut want: Vec<String> = odolab::viz::blueprint::TAB_NAMES
        .iter()
        .map(|t| t.to_string())
        .collect();
    want.push("Compare".into());
    assert_eq!(tabs(&c), (want, "Compare".to_owned()));
    // Each tab keeps its own views: the Frames tab its 3D view, the Compare tab its 2D one.
    let all: Vec<&rerun::log::Chunk> = c.blueprint.iter().collect();
    let names: Vec<String> = rrd::values::<rerun::components::Name>(
        &all,
        ViewBlueprint::descriptor_display_name().component,
    )
    .iter()
    .map(|n| n.as_str().to_owned())
    .collect();
    for view in [
        "Frames: world W",
        "The frames",
        "every integrator × input over GT",
        "APE of each",
    ] {
        assert!(
            names.iter().any(|n| n.starts_with(view)),
            "{view}: {names:?}"
        );
    }
}

#[test]
fn a_run_opens_on_the_tab_asked_for() {
    let (_dir, c) = record(&["--tab", "4"]);
    assert_eq!(tabs(&c).1, "4 Overlay");
}

#[test]
fn the_committed_rbl_is_what_the_code_generates() {
    let committed = rrd::read(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("blueprints/four_windows.rbl"),
    );
    let (msgs, activation) = odolab::viz::blueprint::messages(0, Default::default()).unwrap();
    let generated = rrd::from_messages(msgs);
    let (old, new) = (
        rrd::canonical(&committed.blueprint),
        rrd::canonical(&generated.blueprint),
    );
    let first_difference = old.iter().zip(&new).find(|(a, b)| a != b);
    assert!(
        old == new,
        "blueprints/four_windows.rbl is stale ({} vs {} rows; first difference {first_difference:?}): \
         regenerate it with `cargo run -- blueprint`",
        old.len(),
        new.len()
    );
    assert_eq!(committed.activations, vec![activation]);
}

/// The visual bounds of each 2D view in a recording's blueprint, by view name.
fn visual_bounds(c: &rrd::Contents) -> Vec<(String, rerun::datatypes::Range2D)> {
    use rerun::external::re_sdk_types::blueprint::archetypes::VisualBounds2D;
    let entities = rrd::blueprint_entities(&c.blueprint);
    let mut out = Vec::new();
    for (path, chunks) in &entities {
        let names: Vec<Name> =
            rrd::values(chunks, ViewBlueprint::descriptor_display_name().component);
        let Some(name) = names.first() else { continue };
        if let Some(bounds) = entities.get(&format!("{path}/VisualBounds2D")) {
            let b: Vec<rerun::blueprint::components::VisualBounds2D> =
                rrd::values(bounds, VisualBounds2D::descriptor_range().component);
            out.push((name.to_string(), b[0].0));
        }
    }
    out
}

#[test]
fn the_three_experiment_panels_share_one_framing_that_holds_every_path_and_vector() {
    let (_dir, c) = record(&[
        "--scene",
        "circle",
        "--rot-deg",
        "45",
        "--tx",
        "20",
        "--ty",
        "-15",
    ]);
    let bounds = visual_bounds(&c);
    let panel = |prefix: &str| {
        bounds
            .iter()
            .find(|(n, _)| n.starts_with(prefix))
            .unwrap_or_else(|| panic!("no bounds for {prefix}: {bounds:?}"))
            .1
    };
    let (e1, e2, e3) = (panel("E1 = R·p"), panel("E2 = T·R·p"), panel("E3 = R·T·p"));
    assert_eq!(e1, e2, "E1 and E2 panels framed alike");
    assert_eq!(e2, e3, "E2 and E3 panels framed alike");
    // Every drawn E2 and E3 point, the origin, t and R·t lie inside (the view's y is mirrored).
    let ex = odolab::frames::Experiments::new(45.0, 20.0, -15.0);
    let odo = rrd::by_step::<LineStrip2D>(
        &c.recording,
        Track::Odo.path(),
        LineStrips2D::descriptor_strips().component,
    );
    let inside = |p: glam::DVec2| {
        let [x0, x1] = e2.x_range.0;
        let [y0, y1] = e2.y_range.0;
        x0 <= p.x && p.x <= x1 && y0 <= -p.y && -p.y <= y1
    };
    let mut checked = 0;
    for (step, s) in &odo {
        let p = glam::DVec2::new(f64::from(s[0].0[1].x()), f64::from(s[0].0[1].y()));
        let e = ex.apply(p);
        for q in [e.e2, e.e3] {
            assert!(
                inside(glam::DVec2::from(q)),
                "step {step}: {q:?} outside {e2:?}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * STEPS);
    for v in [glam::DVec2::ZERO, ex.offset_t, ex.rotated_t()] {
        assert!(inside(v), "{v} outside {e2:?}");
    }
    // The GT/ODO view of tab 1 frames only those two: it is much smaller than the panels'.
    let near = panel("XY path");
    let width = |r: rerun::datatypes::Range2D| r.x_range.0[1] - r.x_range.0[0];
    assert!(width(near) < width(e2) / 2.0, "{near:?} vs {e2:?}");
}

#[test]
fn the_continuous_yaw_never_jumps_and_wraps_to_the_plotted_yaw() {
    // square-cw turns clockwise through −180° within half a minute.
    let (_dir, c) = record(&["--scene", "square-cw"]);
    let series = |entity: &str, i: usize| -> Vec<f64> {
        rrd::by_step::<Scalar>(
            &c.recording,
            entity,
            Scalars::descriptor_scalars().component,
        )
        .into_iter()
        .map(|(_, v)| v[i].0.0)
        .collect()
    };
    let mut wrapped_series = 0;
    // plots/yaw_unwrapped holds (ODO, GT).
    for (wrapped, i) in [(paths::YAW_ODO, 0), (paths::YAW_GT, 1)] {
        let unwrapped = format!("{} [{i}]", paths::YAW_UNWRAPPED);
        let (w, u) = (series(wrapped, 0), series(paths::YAW_UNWRAPPED, i));
        assert_eq!((w.len(), u.len()), (STEPS, STEPS));
        let mut jumps_of_the_wrapped = 0;
        for k in 0..STEPS {
            // Same heading: they differ by a whole number of turns.
            let turns = (u[k] - w[k]) / 360.0;
            assert!(
                (turns - turns.round()).abs() < 1e-9,
                "{unwrapped} step {k}: {} vs {}",
                u[k],
                w[k]
            );
            if k > 0 {
                assert!(
                    (u[k] - u[k - 1]).abs() < 20.0,
                    "{unwrapped} jumps at step {k}"
                );
                if (w[k] - w[k - 1]).abs() > 300.0 {
                    jumps_of_the_wrapped += 1;
                }
            }
        }
        if jumps_of_the_wrapped > 0 {
            wrapped_series += 1;
            let min = u.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                min < -180.0,
                "{unwrapped} goes on past −180° clockwise: {min}"
            );
        }
    }
    assert!(wrapped_series > 0, "no yaw wrapped: the test shows nothing");
}

#[test]
fn tab_5_has_the_frames_in_3d_and_the_base_frames_are_the_poses_of_tab_1() {
    let (_dir, c) = record(&["--rot-deg", "30", "--tx", "1", "--ty", "2"]);
    let entities = rrd::blueprint_entities(&c.blueprint);
    // The 3D view: contents, a floor grid, a camera that follows the GT base.
    let view = entities
        .iter()
        .find(|(_, chunks)| {
            rrd::values::<ViewClass>(
                chunks,
                ViewBlueprint::descriptor_class_identifier().component,
            )
            .first()
            .is_some_and(|c| c.0.as_str() == "3D")
        })
        .map(|(p, _)| p.clone())
        .expect("a 3D view");
    let contents: Vec<String> = rrd::values::<QueryExpression>(
        &entities[&format!("{view}/ViewContents")],
        ViewContents::descriptor_query().component,
    )
    .iter()
    .map(|q| q.0.to_string())
    .collect();
    assert_eq!(contents, ["+ /frames/**"]);
    use rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D;
    let tracked: Vec<rerun::components::EntityPath> = rrd::values(
        &entities[&format!("{view}/EyeControls3D")],
        EyeControls3D::descriptor_tracking_entity().component,
    );
    assert_eq!(tracked[0].0.as_str(), format!("/{}", paths::FRAMES_GT_BASE));
    assert!(entities.contains_key(&format!("{view}/LineGrid3D")));

    // {B} and the ODO base frame carry tab 1's poses: translation (x, y, 0) and a rotation by
    // yaw about z, at every step they are logged.
    let scalar = |e: &str| -> std::collections::BTreeMap<i64, f64> {
        rrd::by_step::<Scalar>(&c.recording, e, Scalars::descriptor_scalars().component)
            .into_iter()
            .map(|(k, v)| (k, v[0].0.0))
            .collect()
    };
    for (frame, (x, y, yaw)) in [
        (
            paths::FRAMES_GT_BASE,
            (paths::X_GT, paths::Y_GT, paths::YAW_GT),
        ),
        (
            paths::FRAMES_ODO_BASE,
            (paths::X_ODO, paths::Y_ODO, paths::YAW_ODO),
        ),
        (
            paths::FRAMES_TR_P,
            (paths::X_ODO, paths::Y_ODO, paths::YAW_ODO),
        ),
    ] {
        let (xs, ys, yaws) = (scalar(x), scalar(y), scalar(yaw));
        let t = rrd::by_step::<rerun::components::Translation3D>(
            &c.recording,
            frame,
            rerun::Transform3D::descriptor_translation().component,
        );
        let q = rrd::by_step::<rerun::components::RotationQuat>(
            &c.recording,
            frame,
            rerun::Transform3D::descriptor_quaternion().component,
        );
        assert!(
            t.len() > 50 && t.len() == q.len(),
            "{frame}: {} {}",
            t.len(),
            q.len()
        );
        for ((step, t), (_, q)) in t.iter().zip(&q) {
            let [tx, ty, tz] = t[0].0.0;
            let [qx, qy, qz, qw] = q[0].0.0;
            assert!(
                (f64::from(tx) - xs[step]).abs() < 1e-5
                    && (f64::from(ty) - ys[step]).abs() < 1e-5
                    && tz == 0.0,
                "{frame} step {step}"
            );
            // A rotation about z by yaw: (0, 0, sin(yaw/2), cos(yaw/2)).
            let half = yaws[step].to_radians() / 2.0;
            assert!(qx == 0.0 && qy == 0.0, "{frame} step {step}");
            assert!(
                (f64::from(qz) - half.sin()).abs() < 1e-5
                    && (f64::from(qw) - half.cos()).abs() < 1e-5,
                "{frame} step {step}: {q:?} vs yaw {}",
                yaws[step]
            );
        }
    }
    // The chains' links: {0}·T·R is T then R, {0}·R·T is R then T (t = (1, 2), 30°).
    let link = |e: &str| {
        let t = rrd::by_step::<rerun::components::Translation3D>(
            &c.recording,
            e,
            rerun::Transform3D::descriptor_translation().component,
        );
        let q = rrd::by_step::<rerun::components::RotationQuat>(
            &c.recording,
            e,
            rerun::Transform3D::descriptor_quaternion().component,
        );
        (t[0].1[0].0.0, q[0].1[0].0.0[2])
    };
    let s15 = 15f64.to_radians().sin() as f32;
    assert_eq!(link(paths::FRAMES_TR_T), ([1.0, 2.0, 0.0], 0.0));
    assert_eq!(link(paths::FRAMES_TR_R).0, [0.0; 3]);
    assert!((link(paths::FRAMES_TR_R).1 - s15).abs() < 1e-6);
    assert!((link(paths::FRAMES_RT_R).1 - s15).abs() < 1e-6);
    assert_eq!(link(paths::FRAMES_RT_T), ([1.0, 2.0, 0.0], 0.0));
}

/// The rectangle of a blueprint's visual bounds, in the initial frame (the view's y is mirrored).
/// The rectangle the 2D view whose name starts with `prefix` frames (its blueprint's bounds).
fn view_rect(c: &rrd::Contents, prefix: &str) -> odolab::viz::scenery::Rect {
    let bounds = visual_bounds(c);
    rect_of(
        bounds
            .iter()
            .find(|(n, _)| n.starts_with(prefix))
            .unwrap_or_else(|| panic!("{prefix}: {bounds:?}"))
            .1,
    )
}

fn rect_of(r: rerun::datatypes::Range2D) -> odolab::viz::scenery::Rect {
    odolab::viz::scenery::Rect {
        min: glam::DVec2::new(r.x_range.0[0], -r.y_range.0[1]),
        max: glam::DVec2::new(r.x_range.0[1], -r.y_range.0[0]),
    }
}

/// The views' static labels under these grids, as the file has them: the axes' (rerun draws an
/// arrow's label at its middle) and "start", where and what.
fn static_labels(c: &rrd::Contents, roots: &[&str]) -> Vec<(glam::DVec2, String)> {
    let mut fixed = Vec::new();
    let v2 = |p: &Position2D| glam::DVec2::new(f64::from(p.x()), f64::from(p.y()));
    for root in roots {
        for axes in ["initial_axes", "world_axes"] {
            let entity = format!("{root}/{axes}");
            let Some(origins) = rrd::static_value::<Position2D>(
                &c.recording,
                &entity,
                Arrows2D::descriptor_origins().component,
            ) else {
                continue;
            };
            let vectors = rrd::static_value::<rerun::components::Vector2D>(
                &c.recording,
                &entity,
                Arrows2D::descriptor_vectors().component,
            )
            .unwrap();
            let names = rrd::static_value::<rerun::components::Text>(
                &c.recording,
                &entity,
                Arrows2D::descriptor_labels().component,
            )
            .unwrap();
            for ((o, v), name) in origins.iter().zip(&vectors).zip(&names) {
                let middle = v2(o) + glam::DVec2::new(f64::from(v.x()), f64::from(v.y())) / 2.0;
                fixed.push((middle, name.as_str().to_owned()));
            }
        }
        let entity = format!("{root}/start_label");
        let at = rrd::static_value::<Position2D>(
            &c.recording,
            &entity,
            rerun::Points2D::descriptor_positions().component,
        )
        .unwrap();
        fixed.push((v2(&at[0]), "start".to_owned()));
    }
    fixed
}

#[test]
fn the_labels_at_the_current_pose_never_cover_each_other_nor_a_marker() {
    use odolab::viz::labels;
    use odolab::viz::style::OFFSET_ARROW_LABEL;
    // Every built-in scene, with the ROT_DEG values and translations up to ±20 m.
    for (scene, rot, tx, ty) in [
        ("arena", 0.0, 2.0, 3.0),
        ("square-cw", 45.0, 20.0, -15.0),
        ("square-ccw", 90.0, -20.0, 20.0),
        ("circle", 180.0, 0.5, 0.0),
        ("figure8", -90.0, 0.0, -20.0),
    ] {
        let (_dir, c) = record(&[
            "--scene",
            scene,
            "--rot-deg",
            &rot.to_string(),
            "--tx",
            &tx.to_string(),
            "--ty",
            &ty.to_string(),
        ]);
        let view = |prefix: &str| view_rect(&c, prefix);
        let scale = labels::scale_of_views([view("XY path"), view("E2 = T·R·p"), view("Overlay")]);
        let ex = odolab::frames::Experiments::new(rot, tx, ty);
        let places = |entity: &str| {
            rrd::by_step::<Position2D>(
                &c.recording,
                entity,
                rerun::Points2D::descriptor_positions().component,
            )
        };
        let per_track: Vec<_> = Track::ALL.iter().map(|t| places(t.pose())).collect();
        // The markers: each track's arrow origin at every step (E1–E3 before their transform).
        let origins: Vec<std::collections::BTreeMap<i64, glam::DVec2>> = Track::ALL
            .iter()
            .map(|t| {
                rrd::by_step::<Position2D>(
                    &c.recording,
                    t.pose(),
                    Arrows2D::descriptor_origins().component,
                )
                .into_iter()
                .map(|(k, v)| {
                    (
                        k,
                        glam::DVec2::new(f64::from(v[0].x()), f64::from(v[0].y())),
                    )
                })
                .collect()
            })
            .collect();
        let offset = places(paths::OFFSET_ARROW);
        assert_eq!(offset.len(), 151, "{scene}");
        let texts: Vec<&str> = Track::ALL
            .iter()
            .map(|t| t.label())
            .chain([OFFSET_ARROW_LABEL])
            .collect();
        let sizes: Vec<glam::DVec2> = texts.iter().map(|t| labels::label_size(t, scale)).collect();
        let fixed = static_labels(&c, &[paths::GRID_NEAR, paths::GRID_FAR]);
        assert_eq!(fixed.len(), 10, "{scene}: {fixed:?}");
        let mut before: Option<Vec<glam::DVec2>> = None;
        for k in 0..offset.len() {
            // Where each label is drawn: E1–E3's are logged before their transform.
            let mut centres: Vec<glam::DVec2> = Vec::new();
            for (track, places) in Track::ALL.iter().zip(&per_track) {
                assert_eq!(places[k].0, offset[k].0);
                let p =
                    glam::DVec2::new(f64::from(places[k].1[0].x()), f64::from(places[k].1[0].y()));
                let drawn = ex.apply(p);
                centres.push(match track {
                    Track::Gt | Track::Odo => p,
                    Track::E1 => drawn.e1.into(),
                    Track::E2 => drawn.e2.into(),
                    Track::E3 => drawn.e3.into(),
                });
            }
            centres.push(glam::DVec2::new(
                f64::from(offset[k].1[0].x()),
                f64::from(offset[k].1[0].y()),
            ));
            // A viewer may for a moment show one label's new place with another's previous one
            // (each is an entity of its own): those never meet either.
            if let Some(before) = before.replace(centres.clone()) {
                for (i, b) in before.iter().enumerate() {
                    for (j, c) in centres.iter().enumerate().filter(|(j, _)| *j != i) {
                        let shrink = glam::DVec2::splat(1e-5);
                        assert!(
                            !labels::boxes_overlap(*b, sizes[i] - shrink, *c, sizes[j] - shrink),
                            "{scene} step {}: {}'s label meets where {}'s was",
                            offset[k].0,
                            texts[j],
                            texts[i]
                        );
                    }
                }
            }
            // No current pose's label under or over a static one.
            for (i, c) in centres.iter().enumerate() {
                for (at, name) in &fixed {
                    let shrink = glam::DVec2::splat(1e-5);
                    let size = labels::label_size(name, scale);
                    assert!(
                        !labels::boxes_overlap(*c, sizes[i] - shrink, *at, size - shrink),
                        "{scene} step {}: the label {} meets the static label {name}",
                        offset[k].0,
                        texts[i]
                    );
                }
            }
            // No label hides a pose marker (its arrow, whatever the heading, and a margin).
            let step = offset[k].0;
            for (track, o) in Track::ALL.iter().zip(&origins) {
                let p = o[&step];
                let drawn = ex.apply(p);
                let m = match track {
                    Track::Gt | Track::Odo => p,
                    Track::E1 => drawn.e1.into(),
                    Track::E2 => drawn.e2.into(),
                    Track::E3 => drawn.e3.into(),
                };
                let (mc, ms) = labels::marker_box(m, odolab::viz::style::POSE_ARROW_LENGTH, scale);
                for (i, c) in centres.iter().enumerate() {
                    let shrink = glam::DVec2::splat(1e-5);
                    assert!(
                        !labels::boxes_overlap(*c, sizes[i] - shrink, mc, ms - shrink),
                        "{scene} step {step}: the label {} covers {track:?}'s marker",
                        texts[i]
                    );
                }
            }
            // Nor lies on the path a marker just drew (the last 1.5 s of every track, step by
            // step).
            for (track, o) in Track::ALL.iter().zip(&origins) {
                for behind in (step - 30).max(0)..step {
                    let p = o[&behind];
                    let drawn = ex.apply(p);
                    let q = match track {
                        Track::Gt | Track::Odo => p,
                        Track::E1 => drawn.e1.into(),
                        Track::E2 => drawn.e2.into(),
                        Track::E3 => drawn.e3.into(),
                    };
                    let radius = f64::from(odolab::viz::style::PATH_RADIUS_UI);
                    let (pc, ps) = labels::path_box(q, radius, scale);
                    for (i, c) in centres.iter().enumerate() {
                        let shrink = glam::DVec2::splat(1e-5);
                        assert!(
                            !labels::boxes_overlap(*c, sizes[i] - shrink, pc, ps - shrink),
                            "{scene} step {step}: the label {} lies on {track:?}'s path",
                            texts[i]
                        );
                    }
                }
            }
            for i in 0..centres.len() {
                for j in i + 1..centres.len() {
                    // f32 on the wire: a micrometre of slack.
                    let shrink = glam::DVec2::splat(1e-5);
                    assert!(
                        !labels::boxes_overlap(
                            centres[i],
                            sizes[i] - shrink,
                            centres[j],
                            sizes[j] - shrink
                        ),
                        "{scene} step {}: {} and {} overlap at {:?}, {:?} (scale {scale})",
                        offset[k].0,
                        texts[i],
                        texts[j],
                        centres[i],
                        centres[j]
                    );
                }
            }
        }
    }
}

#[test]
fn the_compare_views_labels_never_cover_each_other_gt_s_label_nor_a_dot() {
    use glam::DVec2;
    use odolab::viz::labels;
    let (_dir, c) = record(&["--compare", "--scene", "circle"]);
    // The Compare view frames what tab 1's XY view frames; the labels are sized for it.
    let rect = |prefix: &str| view_rect(&c, prefix);
    assert_eq!(rect("every integrator"), rect("XY path"));
    let scale = labels::gt_odo_view_scale(rect("every integrator"));
    let at = |entity: &str, component| -> std::collections::BTreeMap<i64, DVec2> {
        rrd::by_step::<Position2D>(&c.recording, entity, component)
            .into_iter()
            .map(|(k, v)| (k, DVec2::new(f64::from(v[0].x()), f64::from(v[0].y()))))
            .collect()
    };
    let positions = rerun::Points2D::descriptor_positions().component;
    let variants: Vec<String> = odolab::odometry::VARIANTS
        .iter()
        .map(|(i, m)| format!("world/compare/{}", odolab::odometry::variant_name(*i, *m)))
        .collect();
    let label_places: Vec<_> = variants
        .iter()
        .map(|v| at(&format!("{v}/label"), positions))
        .collect();
    let dots: Vec<_> = variants
        .iter()
        .map(|v| at(&format!("{v}/pose"), positions))
        .collect();
    let gt_label = at(Track::Gt.pose(), positions);
    let gt_marker = at(Track::Gt.pose(), Arrows2D::descriptor_origins().component);
    // Placed when GT's is: every 4th step.
    assert_eq!(gt_label.len(), 151);
    let texts: Vec<String> = odolab::odometry::VARIANTS
        .iter()
        .map(|(i, m)| format!("{} {}", i.name(), m.name()))
        .collect();
    let sizes: Vec<DVec2> = texts.iter().map(|t| labels::label_size(t, scale)).collect();
    let shrink = DVec2::splat(1e-5);
    // The Compare view shows tab 1's grid, with its axes and start labels.
    let fixed = static_labels(&c, &[paths::GRID_NEAR]);
    assert_eq!(fixed.len(), 5, "{fixed:?}");
    let radius = f64::from(odolab::viz::compare::DOT_RADIUS_UI);
    let dot = DVec2::splat(2.0 * (radius + labels::MARKER_MARGIN_PX) * scale);
    let mut before: Option<(Vec<DVec2>, DVec2)> = None;
    for (step, gt) in &gt_label {
        let placed: Vec<DVec2> = label_places.iter().map(|p| p[step]).collect();
        // Nor where another name, or GT's label, was at the previous placement (a viewer may
        // show both for a moment).
        if let Some((names, gt_before)) = before.replace((placed.clone(), *gt)) {
            let gt_size = labels::label_size("GT", scale);
            for (i, a) in placed.iter().enumerate() {
                assert!(
                    !labels::boxes_overlap(*a, sizes[i] - shrink, gt_before, gt_size - shrink),
                    "step {step}: {} meets where GT's label was",
                    texts[i]
                );
                for (j, b) in names.iter().enumerate().filter(|(j, _)| *j != i) {
                    assert!(
                        !labels::boxes_overlap(*a, sizes[i] - shrink, *b, sizes[j] - shrink),
                        "step {step}: {} meets where {} was",
                        texts[i],
                        texts[j]
                    );
                }
            }
        }
        for (i, a) in placed.iter().enumerate() {
            for (j, b) in placed.iter().enumerate().skip(i + 1) {
                assert!(
                    !labels::boxes_overlap(*a, sizes[i] - shrink, *b, sizes[j] - shrink),
                    "step {step}: {} meets {}",
                    texts[i],
                    texts[j]
                );
            }
            for (p, name) in &fixed {
                let size = labels::label_size(name, scale);
                assert!(
                    !labels::boxes_overlap(*a, sizes[i] - shrink, *p, size - shrink),
                    "step {step}: {} meets the static label {name}",
                    texts[i]
                );
            }
            let gt_size = labels::label_size("GT", scale);
            assert!(
                !labels::boxes_overlap(*a, sizes[i] - shrink, *gt, gt_size - shrink),
                "step {step}: {} meets GT's label",
                texts[i]
            );
            for d in &dots {
                assert!(
                    !labels::boxes_overlap(*a, sizes[i] - shrink, d[step], dot - shrink),
                    "step {step}: {} covers a dot",
                    texts[i]
                );
            }
            let (m, m_size) = labels::marker_box(
                gt_marker[step],
                odolab::viz::style::POSE_ARROW_LENGTH,
                scale,
            );
            assert!(
                !labels::boxes_overlap(*a, sizes[i] - shrink, m, m_size - shrink),
                "step {step}: {} covers GT's marker",
                texts[i]
            );
        }
    }
}
