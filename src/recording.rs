//! Reads odolab's `.rrd` recordings back with rerun's own decoder: the messages (for the tests'
//! checks) and the raw measurements a run recorded (`raw/…`, see `viz::paths`), from which
//! export and replay compute the run again.
//!
//! A file that is not a Rerun recording, from another Rerun version, or not odolab's is an error
//! (bad input). A recording cut short (a crash, a full disk) is read up to where it stops: what it
//! holds is returned, with what stopped it.

use crate::error::bad_input;
use crate::frames::{ExperimentParams, Pose2};
use crate::odometry::{InputMode, Integrator, WheelGeometry};
use crate::sim::{Geometry, Sample};
use crate::uncertainty::WheelNoise;
use crate::viz::outputs::RERUN_VERSION;
use crate::viz::paths::{
    APP_ID, EXPERIMENT_SUMMARY, RAW_GEOMETRY, RAW_RUN, RAW_SAMPLE, RAW_SETTINGS, TIMELINE_STEP,
    WHEEL_LEFT, WHEEL_RIGHT,
};
use crate::viz::style::RAW_FORMAT;
use re_log_encoding::DecoderApp;
use rerun::external::re_log_types::{LogMsg, StoreKind};
use rerun::log::Chunk;
use std::collections::BTreeMap;
use std::path::Path;

/// The messages of a file, and why reading stopped early if it did.
pub struct Messages {
    pub messages: Vec<LogMsg>,
    /// The decoder's error after the last good message (a recording cut short).
    pub cut_short: Option<String>,
}

/// Every message of an `.rrd` / `.rbl` file. Fails (bad input) when not even the file's start
/// decodes: not a Rerun file, or another Rerun version's.
pub fn read_messages(path: &Path) -> anyhow::Result<Messages> {
    let file = std::fs::File::open(path)
        .map_err(|e| bad_input(format!("cannot open {}: {e}", path.display())))?;
    let mut messages = Vec::new();
    let mut cut_short = None;
    for m in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        match m {
            Ok(m) => messages.push(m),
            Err(e) => {
                cut_short = Some(e.to_string());
                break;
            }
        }
    }
    if messages.is_empty() {
        return Err(bad_input(format!(
            "{} is not a Rerun {RERUN_VERSION} recording{}",
            path.display(),
            cut_short.map_or(" (it holds no message)".to_owned(), |e| format!(": {e}"))
        )));
    }
    Ok(Messages {
        messages,
        cut_short,
    })
}

/// The recording store's chunks of some messages (blueprints left out).
pub fn recording_chunks(messages: &[LogMsg]) -> anyhow::Result<Vec<Chunk>> {
    messages
        .iter()
        .filter_map(|m| match m {
            LogMsg::ArrowMsg(store, arrow) if store.kind() == StoreKind::Recording => {
                Some(Chunk::from_arrow_msg(arrow).map_err(anyhow::Error::from))
            }
            _ => None,
        })
        .collect()
}

/// One recorded step: the measurement, the segment it belongs to, the parameters its E1–E3 used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawStep {
    pub step: u64,
    pub sample: Sample,
    pub segment: u64,
    pub params: ExperimentParams,
}

/// What a run recorded about itself: enough to compute every record again.
#[derive(Debug, Clone, PartialEq)]
pub struct RawRun {
    /// What the simulator reported.
    pub geometry: Geometry,
    /// What odometry used (the reported geometry unless the run was told otherwise).
    pub wheels: WheelGeometry,
    /// The k_l, k_r its covariance used.
    pub noise: WheelNoise,
    pub integrator: Integrator,
    pub input: InputMode,
    pub odolab_version: String,
    /// The source the run read, as its experiment text describes it.
    pub source: Option<String>,
    /// Every step the file holds, in order (step 0, the initial state, first).
    pub steps: Vec<RawStep>,
    /// Why the file ended early, if it did (the steps before are complete).
    pub cut_short: Option<String>,
}

impl RawRun {
    /// Simulated seconds the steps cover, over every segment (as a run counts its duration).
    pub fn elapsed(&self) -> f64 {
        let mut total = 0.0;
        let mut start = self.steps.first();
        for pair in self.steps.windows(2) {
            if pair[1].segment != pair[0].segment {
                total += pair[0].sample.t - start.map_or(0.0, |s| s.sample.t);
                start = Some(&pair[1]);
            }
        }
        let last = self.steps.last().map_or(0.0, |s| s.sample.t);
        total + last - start.map_or(0.0, |s| s.sample.t)
    }
}

/// Reads the raw measurements of an odolab recording.
pub fn read_raw_run(path: &Path) -> anyhow::Result<RawRun> {
    let Messages {
        messages,
        cut_short,
    } = read_messages(path)?;
    let not_ours = |what: &str| {
        bad_input(format!(
            "{} is not a recording odolab can compute again: {what} (recordings of `odolab run` \
             from odolab 0.1 with raw/ entities are)",
            path.display()
        ))
    };
    let app = messages.iter().find_map(|m| match m {
        LogMsg::SetStoreInfo(info) if info.info.store_id.kind() == StoreKind::Recording => {
            Some(info.info.application_id().to_string())
        }
        _ => None,
    });
    match app.as_deref() {
        Some(APP_ID) => {}
        Some(crate::viz::paths::CALIBRATION_APP_ID) => {
            return Err(not_ours(
                "it is the lesson of `odolab calibrate` (application id `odolab-calibrate`), \
                 not a run",
            ));
        }
        Some(other) => return Err(not_ours(&format!("its application id is `{other}`"))),
        None => return Err(not_ours("it has no recording store")),
    }
    let chunks = recording_chunks(&messages).map_err(|e| not_ours(&e.to_string()))?;
    let settings = static_text(&chunks, RAW_SETTINGS).ok_or_else(|| not_ours("no raw/settings"))?;
    let settings: serde_json::Value =
        serde_json::from_str(&settings).map_err(|e| not_ours(&format!("raw/settings: {e}")))?;
    // Format 1 (odolab before the leaner recordings) had eight raw scalars with ω_l, ω_r, and
    // the run's state at every step; format 2 takes ω from the wheels' series and logs the state
    // when it changes.
    let format = settings["format"].as_u64().unwrap_or_default();
    if !(1..=RAW_FORMAT).contains(&format) {
        return Err(not_ours(&format!(
            "raw/settings format {} (this odolab reads formats 1 to {RAW_FORMAT})",
            settings["format"]
        )));
    }
    let named = |key: &str| settings[key].as_str().unwrap_or_default().to_owned();
    let integrator = <Integrator as clap::ValueEnum>::from_str(&named("integrator"), false)
        .map_err(|e| not_ours(&format!("raw/settings integrator: {e}")))?;
    let input = <InputMode as clap::ValueEnum>::from_str(&named("input"), false)
        .map_err(|e| not_ours(&format!("raw/settings input: {e}")))?;
    let noise: WheelNoise = serde_json::from_value(settings["noise"].clone())
        .map_err(|e| not_ours(&format!("raw/settings noise: {e}")))?;
    let (wheels, geometry) = match static_scalars(&chunks, RAW_GEOMETRY).as_deref() {
        Some(&[left, right, half, wheel_radius, half_track, dt]) => (
            WheelGeometry {
                wheel_radius_left: left,
                wheel_radius_right: right,
                half_track: half,
            },
            Geometry {
                wheel_radius,
                half_track,
                dt,
            },
        ),
        _ => return Err(not_ours("no raw/geometry of six values")),
    };
    let samples = by_step(&chunks, RAW_SAMPLE);
    let runs = by_step(&chunks, RAW_RUN);
    let [left, right] = [WHEEL_LEFT, WHEEL_RIGHT].map(|e| by_step(&chunks, e));
    let mut steps = Vec::with_capacity(samples.len());
    for (step, s) in &samples {
        // A step whose rows did not all reach the file is not complete: stop before it. The
        // run's state is the latest at the step (format 1: at the step itself).
        let run = match format {
            1 => runs.get(step),
            _ => runs.range(..=step).next_back().map(|(_, r)| r),
        };
        let wheel = |w: &BTreeMap<u64, Vec<f64>>| w.get(step).and_then(|v| v.first().copied());
        let (t, omega_l, omega_r, angle_l, angle_r, x, y, yaw) = match *s.as_slice() {
            [t, omega_l, omega_r, angle_l, angle_r, x, y, yaw] if format == 1 => {
                (t, omega_l, omega_r, angle_l, angle_r, x, y, yaw)
            }
            [t, angle_l, angle_r, x, y, yaw] if format > 1 => {
                let (Some(omega_l), Some(omega_r)) = (wheel(&left), wheel(&right)) else {
                    break;
                };
                (t, omega_l, omega_r, angle_l, angle_r, x, y, yaw)
            }
            _ => break,
        };
        let Some(&[segment, rot_deg, tx, ty]) = run.map(Vec::as_slice) else {
            break;
        };
        steps.push(RawStep {
            step: *step,
            sample: Sample {
                t,
                omega_l,
                omega_r,
                angle_l,
                angle_r,
                gt_world: Pose2::new(x, y, yaw),
            },
            segment: segment as u64,
            params: ExperimentParams { rot_deg, tx, ty },
        });
    }
    // Steps are consecutive from 0; a gap means what follows it is not usable.
    let consecutive = steps
        .iter()
        .enumerate()
        .take_while(|(i, s)| s.step == *i as u64)
        .count();
    steps.truncate(consecutive);
    if steps.is_empty() {
        return Err(not_ours("it holds no complete step"));
    }
    // The summary is the last thing a run logs: while its view still shows the placeholder the
    // run did not end normally (the decoder itself stops quietly at a message cut in the middle).
    let finished = static_text(&chunks, EXPERIMENT_SUMMARY)
        .is_some_and(|text| text != crate::viz::sink::SUMMARY_PENDING);
    let cut_short = cut_short.or_else(|| {
        (!finished).then(|| "the run's summary is missing: it did not end normally".to_owned())
    });
    Ok(RawRun {
        geometry,
        wheels,
        noise,
        integrator,
        input,
        odolab_version: named("odolab_version"),
        source: settings["source"].as_str().map(str::to_owned),
        steps,
        cut_short,
    })
}

/// The values of an entity's scalars at every step, by step.
fn by_step(chunks: &[Chunk], entity: &str) -> BTreeMap<u64, Vec<f64>> {
    let component = rerun::Scalars::descriptor_scalars().component;
    let entity = format!("/{entity}");
    let mut out = BTreeMap::new();
    for c in chunks
        .iter()
        .filter(|c| !c.is_static() && c.entity_path().to_string() == entity)
    {
        let steps = c
            .iter_component_indices(TIMELINE_STEP.into(), component)
            .map(|(t, _)| t.as_i64());
        let values = c
            .iter_component::<rerun::components::Scalar>(component)
            .map(|v| v.iter().map(|s| s.0.0).collect::<Vec<f64>>());
        for (step, v) in steps.zip(values) {
            if let Ok(step) = u64::try_from(step) {
                out.insert(step, v);
            }
        }
    }
    out
}

fn static_scalars(chunks: &[Chunk], entity: &str) -> Option<Vec<f64>> {
    let component = rerun::Scalars::descriptor_scalars().component;
    let entity = format!("/{entity}");
    chunks
        .iter()
        .filter(|c| c.is_static() && c.entity_path().to_string() == entity)
        .filter_map(|c| {
            c.iter_component::<rerun::components::Scalar>(component)
                .last()
                .map(|v| v.iter().map(|s| s.0.0).collect())
        })
        .next_back()
}

fn static_text(chunks: &[Chunk], entity: &str) -> Option<String> {
    let component = rerun::TextDocument::descriptor_text().component;
    let entity = format!("/{entity}");
    chunks
        .iter()
        .filter(|c| c.is_static() && c.entity_path().to_string() == entity)
        .filter_map(|c| {
            c.iter_component::<rerun::components::Text>(component)
                .last()
                .and_then(|v| v.first().map(|t| t.as_str().to_owned()))
        })
        .next_back()
}
