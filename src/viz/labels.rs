//! Where the labels of the current poses go, so that none covers another: GT and ODO sit on top
//! of each other most of a run, E2, E3 and the E2 → E3 arrow's label crowd when (R − I)·t is
//! short. Each label is placed in turn at the first spot around its point where its box meets no
//! label placed before and no pose marker (below, above, right, left, the diagonals, then farther
//! out), so the markers stay visible too.
//!
//! Sizes are in metres: a label's on-screen size times the scale of the most crowded view that
//! shows it (metres per pixel), so the boxes are never smaller than what the viewer draws.

use super::paths::{PerTrack, Track};
use super::scenery::Rect;
use glam::DVec2;

/// The top views at a 1600×1000 window, pixels, with the tracks each frames: tab 1's XY view,
/// one of tab 3's three panels, tab 4's overlay.
const VIEWS: [([f64; 2], &[Track]); 3] = [
    ([800.0, 780.0], &[Track::Gt, Track::Odo]),
    (
        [530.0, 640.0],
        &[Track::Odo, Track::E1, Track::E2, Track::E3],
    ),
    ([1060.0, 880.0], &Track::ALL),
];

/// Metres per pixel of the most crowded top view, for these track bounds (a larger window
/// only makes the labels' boxes smaller than assumed: still apart).
pub fn scale(bounds: &PerTrack<Rect>) -> f64 {
    scale_of_views(VIEWS.map(|(_, tracks)| {
        tracks
            .iter()
            .map(|&t| bounds[t])
            .reduce(Rect::union)
            .expect("tracks")
    }))
}

/// Metres per pixel before anything is known of the paths (CoppeliaSim: no arena), when the
/// viewer frames the views on the default grids (`reference::default_grid_rect`) by itself.
pub fn default_scale() -> f64 {
    scale(&PerTrack::from_fn(|_| {
        super::reference::default_grid_rect()
    }))
}

/// Metres per pixel of tab 1's XY view, which frames GT and ODO (as `--compare`'s view does, at
/// about the same size); on the default grid while nothing is known of the paths.
pub fn gt_odo_scale(bounds: Option<&PerTrack<Rect>>) -> f64 {
    gt_odo_view_scale(
        bounds.map_or_else(super::reference::default_grid_rect, |b| {
            b[Track::Gt].union(b[Track::Odo])
        }),
    )
}

/// Metres per pixel of tab 1's XY view when it frames `rect`.
pub fn gt_odo_view_scale(rect: Rect) -> f64 {
    let (px, _) = VIEWS[0];
    let size = rect.max - rect.min;
    (size.x / px[0]).max(size.y / px[1])
}

/// The same from the rectangles the three top views frame (tab 1's XY, a tab 3 panel, tab 4's
/// overlay), as their blueprint's visual bounds say.
pub fn scale_of_views(rects: [Rect; 3]) -> f64 {
    VIEWS
        .iter()
        .zip(rects)
        .map(|((px, _), r)| {
            let size = r.max - r.min;
            (size.x / px[0]).max(size.y / px[1])
        })
        .fold(0.0, f64::max)
}

/// Whether two labels' boxes (centres and sizes, metres) overlap.
pub fn boxes_overlap(a: DVec2, a_size: DVec2, b: DVec2, b_size: DVec2) -> bool {
    overlap(a, a_size, b, b_size)
}

/// A label's box on screen, pixels: rerun's 2D labels are about this tall, and this wide per
/// character plus padding.
pub const LABEL_HEIGHT_PX: f64 = 22.0;
pub const LABEL_CHAR_PX: f64 = 8.0;
pub const LABEL_PADDING_PX: f64 = 16.0;

/// The size of a label of `text` at `m_per_px`, metres.
pub fn label_size(text: &str, m_per_px: f64) -> DVec2 {
    let chars = text.chars().count() as f64;
    DVec2::new(chars * LABEL_CHAR_PX + LABEL_PADDING_PX, LABEL_HEIGHT_PX) * m_per_px
}

/// Whether two centred boxes overlap.
fn overlap(a: DVec2, a_size: DVec2, b: DVec2, b_size: DVec2) -> bool {
    let d = (a - b).abs();
    let reach = (a_size + b_size) / 2.0;
    d.x < reach.x && d.y < reach.y
}

/// Room kept around a pose marker, pixels, beyond its arrow's length.
pub const MARKER_MARGIN_PX: f64 = 6.0;

/// The box a pose marker can cover whatever its heading: its arrow's length (metres) and a margin
/// all around its origin.
pub fn marker_box(origin: DVec2, arrow_length: f64, m_per_px: f64) -> (DVec2, DVec2) {
    let half = arrow_length + MARKER_MARGIN_PX * m_per_px;
    (origin, DVec2::splat(2.0 * half))
}

/// Room kept around a path line, pixels, beyond its half width.
pub const PATH_MARGIN_PX: f64 = 3.0;

/// The box around a point of a path (`half_width_px`: the line's half width in UI points) that a
/// label keeps clear of, so it never lies on the path its marker just drew.
pub fn path_box(point: DVec2, half_width_px: f64, m_per_px: f64) -> (DVec2, DVec2) {
    (
        point,
        DVec2::splat(2.0 * (half_width_px + PATH_MARGIN_PX) * m_per_px),
    )
}

/// The centre of each label (points and sizes in the same order), none overlapping another nor
/// any of the `obstacles` (centred boxes: the pose markers, so a label never hides one).
pub fn place(points: &[DVec2], sizes: &[DVec2], obstacles: &[(DVec2, DVec2)]) -> Vec<DVec2> {
    place_steadily(points, sizes, obstacles, None)
}

/// [`place`], after an earlier placement: no label goes where another label was. A viewer gets
/// each label on an entity of its own, so for a moment it may show one label's new place with
/// another's old one; these never meet (two labels that swapped sides would). A label is not
/// kept on its old side: following a moving marker, that side is soon over the path it left.
pub fn place_steadily(
    points: &[DVec2],
    sizes: &[DVec2],
    obstacles: &[(DVec2, DVec2)],
    previous: Option<&[DVec2]>,
) -> Vec<DVec2> {
    // The previous centres, in the labels' order (a placement of other labels is no guide).
    let previous = previous.filter(|p| p.len() == points.len());
    let mut placed: Vec<(DVec2, DVec2)> = Vec::with_capacity(points.len());
    for (i, (&p, &size)) in points.iter().zip(sizes).enumerate() {
        let (dx, dy) = (size.x / 2.0 + size.y * 0.3, size.y * 0.8);
        let candidates = [1.0, 2.0, 3.0, 4.0, 6.0, 8.0].into_iter().flat_map(|k| {
            [
                DVec2::new(0.0, -dy),
                DVec2::new(0.0, dy),
                DVec2::new(dx, 0.0),
                DVec2::new(-dx, 0.0),
                DVec2::new(dx, -dy),
                DVec2::new(-dx, -dy),
                DVec2::new(dx, dy),
                DVec2::new(-dx, dy),
            ]
            .map(move |o| p + o * k)
        });
        // The labels placed so far, and where the others were.
        let others_before = previous.into_iter().flat_map(|prev| {
            prev.iter()
                .zip(sizes)
                .enumerate()
                .filter(move |(j, _)| *j != i)
                .map(|(_, (&c, &s))| (c, s))
        });
        let labels: Vec<(DVec2, DVec2)> = placed.iter().copied().chain(others_before).collect();
        let free = |c: DVec2, against: &[(DVec2, DVec2)]| {
            against.iter().all(|&(q, s)| !overlap(c, size, q, s))
        };
        let mut first_apart = None;
        let mut spot = None;
        for c in candidates {
            if free(c, &labels) {
                first_apart.get_or_insert(c);
                if free(c, obstacles) {
                    spot = Some(c);
                    break;
                }
            }
        }
        // Labels never cover each other; when every spot near enough covers some marker (dozens
        // of markers in one place), the first spot apart from the other labels.
        let spot = spot.or(first_apart).unwrap_or(p);
        placed.push((spot, size));
    }
    placed.into_iter().map(|(c, _)| c).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_overlaps(centres: &[DVec2], sizes: &[DVec2]) -> bool {
        (0..centres.len()).all(|i| {
            (i + 1..centres.len()).all(|j| !overlap(centres[i], sizes[i], centres[j], sizes[j]))
        })
    }

    #[test]
    fn after_a_placement_no_label_lands_where_another_was() {
        // GT's and ODO's markers side by side; GT's label went below, ODO's above. Now a marker
        // sits below GT: unconstrained, GT's label would take ODO's old place above.
        let sizes: Vec<DVec2> = ["GT", "ODO"].iter().map(|t| label_size(t, 0.01)).collect();
        let points = vec![DVec2::ZERO, DVec2::new(0.01, 0.0)];
        let (dy, h) = (0.8 * 0.22, 0.22);
        let previous = [DVec2::new(0.0, -dy), DVec2::new(0.01, dy)];
        let blocked = [(DVec2::new(0.0, -dy), DVec2::new(0.5, h))];
        let free = place(&points, &sizes, &blocked);
        assert!(
            overlap(free[0], sizes[0], previous[1], sizes[1]),
            "{free:?}"
        );
        let steady = place_steadily(&points, &sizes, &blocked, Some(&previous));
        for (i, j) in [(0, 1), (1, 0)] {
            assert!(
                !overlap(steady[i], sizes[i], previous[j], sizes[j]),
                "{steady:?}"
            );
        }
        assert!(no_overlaps(&steady, &sizes));
        assert!(steady.iter().zip(&sizes).all(|(c, s)| !overlap(
            *c,
            *s,
            blocked[0].0,
            blocked[0].1
        )));
    }

    #[test]
    fn labels_at_one_point_are_spread_apart() {
        let sizes: Vec<DVec2> = ["GT", "ODO", "E1 = R·p", "E2 = T·R·p", "E3 = R·T·p"]
            .iter()
            .map(|t| label_size(t, 0.01))
            .collect();
        let points = vec![DVec2::new(1.0, 2.0); 5];
        let centres = place(&points, &sizes, &[]);
        assert!(no_overlaps(&centres, &sizes), "{centres:?}");
        // The first goes just below its point: 0.8 label heights.
        assert!((centres[0] - DVec2::new(1.0, 2.0 - 0.8 * 0.22)).length() < 1e-12);
    }

    #[test]
    fn a_label_steps_aside_from_its_own_marker() {
        // An arrow 0.35 m long at 0.01 m/px: the box is ±(0.35 + 0.06) m; the label (0.22 m tall)
        // goes below it, at the first multiple of 0.8 heights that clears it: k = 3.
        let size = label_size("GT", 0.01);
        let centres = place(
            &[DVec2::ZERO],
            &[size],
            &[marker_box(DVec2::ZERO, 0.35, 0.01)],
        );
        assert!(
            (centres[0] - DVec2::new(0.0, -3.0 * 0.8 * 0.22)).length() < 1e-12,
            "{centres:?}"
        );
    }

    #[test]
    fn a_label_alone_stays_next_to_its_point() {
        let sizes = [label_size("GT", 0.01), label_size("ODO", 0.01)];
        let points = [DVec2::ZERO, DVec2::new(5.0, 0.0)];
        let centres = place(&points, &sizes, &[]);
        assert_eq!(centres[1], DVec2::new(5.0, -0.8 * 0.22));
    }

    #[test]
    fn labels_of_points_in_a_crowded_pattern_never_overlap() {
        // Points on a 0.1 m lattice around the origin, labels 0.3 m wide: every arrangement of six
        // of them (like GT, ODO, E1–E3 and the offset's label in the overlay).
        let sizes: Vec<DVec2> = (0..6).map(|_| label_size("E2 = T·R·p", 0.003)).collect();
        for seed in 0..500u64 {
            let points: Vec<DVec2> = (0..6)
                .map(|i| {
                    let h = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(i * 1442695040888963407);
                    DVec2::new(((h >> 20) % 7) as f64 * 0.1, ((h >> 40) % 7) as f64 * 0.1)
                })
                .collect();
            let markers: Vec<_> = points.iter().map(|&p| marker_box(p, 0.05, 0.003)).collect();
            let centres = place(&points, &sizes, &markers);
            assert!(
                no_overlaps(&centres, &sizes),
                "seed {seed}: {points:?} → {centres:?}"
            );
            // And none covers a marker (here there is room for that).
            for (c, s) in centres.iter().zip(&sizes) {
                for (m, ms) in &markers {
                    assert!(!overlap(*c, *s, *m, *ms), "seed {seed}: {c} covers {m}");
                }
            }
        }
    }
}
