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
    // Besides, only the experiment tracks' transforms are temporal (one row: no live change),
    // so that a live change of ROT_DEG, TX, TY can replace them; the rest is static.
    for track in [Track::E1, Track::E2, Track::E3] {
        assert_eq!(
            rows.get(&format!("/{}", track.root())),
            Some(&1),
            "{rows:?}"
        );
    }
    assert_eq!(rows.len(), paths::per_step_entities().len() + 3, "{rows:?}");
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
        ("yaw(t)", "TimeSeries", vec!["+ /plots/yaw/**"]),
        (
            "XY path",
            "2D",
            vec!["+ /world/arena/**", "+ /world/gt/**", "+ /world/odo/**"],
        ),
        ("e_x", "TimeSeries", vec!["+ /plots/error/x/**"]),
        ("e_y", "TimeSeries", vec!["+ /plots/error/y/**"]),
        ("e_yaw", "TimeSeries", vec!["+ /plots/error/yaw/**"]),
        (
            "E1 = R·p",
            "2D",
            vec!["+ /world/arena/**", "+ /world/odo/**", "+ /world/e1/**"],
        ),
        (
            "E2 = T·R·p",
            "2D",
            vec!["+ /world/arena/**", "+ /world/odo/**", "+ /world/e2/**"],
        ),
        (
            "E3 = R·T·p",
            "2D",
            vec!["+ /world/arena/**", "+ /world/odo/**", "+ /world/e3/**"],
        ),
        (
            "Overlay",
            "2D",
            vec![
                "+ /world/arena/**",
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
        // The view's contents are the arena and track roots (plus the E2 → E3 arrow): each
        // track's path is overridden, nothing else.
        let mut tracks: Vec<String> = v.3[1..]
            .iter()
            .map(|q| q.trim_start_matches("+ /").trim_end_matches("/**"))
            .filter(|root| *root != paths::OFFSET_ARROW)
            .map(|root| format!("{root}/path"))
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
