//! The Rerun sink: every step to the live viewers (row by row) and to the file (column chunks),
//! the blueprint and styling up front, the summary at the end.

use super::columns::ColumnBuffer;
use super::experiment_doc::{RunDescription, describe};
use super::frame::Framer;
use super::live::RowWriter;
use super::outputs::{Outputs, WebServerGuard};
use super::paths::{
    EXPERIMENT_CHANGES, EXPERIMENT_DOC, EXPERIMENT_SUMMARY, PerTrack, TIMELINE_SIM_TIME,
    TIMELINE_STEP, Track,
};
use super::scenery::{Rect, Scenery, track_bounds};
use super::uncertainty::{self, UncertaintyColumns, UncertaintyLayer};
use super::{blueprint, frames3d, labels, reference, style};
use crate::estimator::StepRecord;
use crate::frames::{ExperimentParams, homogeneous};
use crate::metrics::RunSummary;
use crate::pipeline::Sink;
use crate::steering::Position;
use rerun::{RecordingStream, TextDocument, TextLog};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What the summary view says until the run ends (a recording that still says it did not end
/// normally: `recording::read_raw_run`).
pub const SUMMARY_PENDING: &str =
    "*The run summary (errors, drift, E3 − E2) appears here when the run ends.*";

/// A file chunk is written after this many steps…
pub const FILE_CHUNK_STEPS: usize = 4096;
/// …or once its first buffered step is this old (paced runs: bounds what a crash could lose).
pub const FILE_CHUNK_MAX_AGE: Duration = Duration::from_secs(10);

struct FileOutput {
    rec: RecordingStream,
    chunk_steps: usize,
    path: PathBuf,
    buffer: ColumnBuffer,
    uncertainty: UncertaintyColumns,
    oldest: Option<Instant>,
    steps: u64,
}

/// Whether writing a chunk waits for the file writer to have it.
#[derive(Clone, Copy)]
enum Wait {
    /// Mid-run: the writer works in parallel; a failure it reported is caught at the next chunk.
    No,
    /// At the start and the end: the file must hold everything sent.
    ForWriter,
}

impl FileOutput {
    /// Sends the buffered steps as column chunks. A writer that failed (disk full, file gone)
    /// is an error here, not silence until the end of the run.
    fn write_chunk(&mut self, wait: Wait) -> anyhow::Result<()> {
        self.buffer.flush(&self.rec)?;
        self.uncertainty.flush(&self.rec)?;
        self.oldest = None;
        let checked = match wait {
            Wait::No => self.writer_error().map_or(Ok(()), Err),
            Wait::ForWriter => self.wait_written(),
        };
        checked.map_err(|cause| {
            anyhow::anyhow!(
                "cannot write {} ({cause}); what was written before stays readable, without \
                 the file's footer",
                self.path.display()
            )
        })
    }

    /// The error rerun's file writer reported for this file, if any.
    fn writer_error(&self) -> Option<String> {
        let path = self.path.display().to_string();
        super::diagnostics::last_error().filter(|e| e.contains(&path))
    }

    /// Waits until the file writer has everything sent so far, or says why it never will.
    /// rerun's own flush can wait forever once its writer thread has died (seen with a reader
    /// of a FIFO going away), so wait in short slices and watch for the writer's error.
    fn wait_written(&self) -> Result<(), String> {
        use rerun::sink::SinkFlushError;
        let deadline = Instant::now() + WRITE_PATIENCE;
        loop {
            match self.rec.flush_with_timeout(Duration::from_millis(100)) {
                Ok(()) => return Ok(()),
                Err(SinkFlushError::Timeout) => {}
                Err(e) => return Err(self.writer_error().unwrap_or(e.to_string())),
            }
            if let Some(e) = self.writer_error() {
                return Err(e);
            }
            if Instant::now() >= deadline {
                return Err(format!(
                    "the file writer did not finish within {} s",
                    WRITE_PATIENCE.as_secs()
                ));
            }
        }
    }

    /// A stream whose writer failed may hang when dropped (rerun flushes it without a timeout):
    /// leak it instead; the process is about to report the failure and exit.
    fn abandon(self) {
        std::mem::forget(self.rec);
    }
}

/// Writes the file's buffered steps (if there is a file); a file that failed is taken out of
/// `slot` and abandoned, so nothing else tries to write or drop it.
fn write_chunk_or_abandon(slot: &mut Option<FileOutput>, wait: Wait) -> anyhow::Result<()> {
    let Some(file) = slot else {
        return Ok(());
    };
    file.write_chunk(wait).inspect_err(|_| {
        if let Some(failed) = slot.take() {
            failed.abandon();
        }
    })
}

/// How long the file writer may take to accept a chunk before the file counts as failed.
const WRITE_PATIENCE: Duration = Duration::from_secs(30);

/// What a finished file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct SavedFile {
    pub path: PathBuf,
    /// Records written: the initial state and every step after it.
    pub records: u64,
    pub bytes: u64,
}

pub struct RerunSink {
    framer: Framer,
    /// ODO's ellipses and yaw band (`viz::uncertainty`).
    uncertainty: UncertaintyLayer,
    rows: RowWriter,
    /// What the experiment document describes (its parameters change with live keys; the
    /// summary is appended to the document at the end of the run).
    run: RunDescription,
    /// Where each track went, to frame the 2D views at the end of a run whose arena was not
    /// known up front (CoppeliaSim).
    extents: Option<PerTrack<Option<Rect>>>,
    /// Where each track can be when the arena is known (grown by every change of parameters),
    /// and the floor it comes from.
    bounds: Option<(PerTrack<Rect>, [glam::DVec2; 4])>,
    /// Every predicted E3 − E2 of the run, which frame its plot.
    offsets: Vec<glam::DVec2>,
    /// Whether the experiment tracks' transforms are logged yet (at the first record).
    transforms_logged: bool,
    /// Sim time and step of the latest record (the ±180° lines end there).
    last: Option<(f64, u64)>,
    /// Where the initial frame {0} is in the world (known from the first record).
    initial_world: Option<crate::frames::Pose2>,
    live: Option<RecordingStream>,
    file: Option<FileOutput>,
    // Keeps the web viewer's HTTP server up until the sink is dropped.
    _web_server: Option<WebServerGuard>,
    /// What `--web` keeps for late joiners.
    web_history: Option<super::lesson_server::HistoryProbe>,
    /// What the file holds, once the sink has finished.
    saved: Option<SavedFile>,
    /// GT's label as last placed, for `--compare`'s labels to keep clear of (None until a
    /// Compare view asks for it: nothing is published without one).
    gt_label: Option<super::compare::SharedGtLabel>,
}

impl RerunSink {
    /// Sends the blueprint, the styling and the experiment description to every output.
    /// `scenery`: the arena's outlines and where each track can be, when the arena is known.
    pub fn new(
        outputs: Outputs,
        run: &RunDescription,
        scenery: Option<&Scenery>,
    ) -> anyhow::Result<Self> {
        let offsets = vec![run.estimator.experiments.predicted_offset()];
        let doc = TextDocument::from_markdown(describe(run));
        let streams = outputs
            .live
            .iter()
            .chain(outputs.file.as_ref().map(|(rec, _)| rec));
        for rec in streams {
            blueprint::send(
                rec,
                outputs.tab,
                blueprint::Framing {
                    tracks: scenery.map(|s| &s.bounds),
                    offsets: &offsets,
                    compare: run.compare,
                    check: run.check,
                },
            )?;
            style::log_styling(rec)?;
            uncertainty::log_styling(rec)?;
            if outputs
                .live
                .as_ref()
                .is_some_and(|live| std::ptr::eq(live, rec))
            {
                style::log_live_tail_styling(rec)?;
            }
            if let Some(scenery) = scenery {
                style::log_arena(rec, &scenery.outlines)?;
            }
            // The grids and axes come with the first record, which tells where the world is.
            reference::log_start(rec)?;
            frames3d::log_static(rec, &run.geometry, scenery.map_or(&[][..], |s| &s.outlines))?;
            rec.log_static(EXPERIMENT_DOC, &doc)?;
            style::log_raw_settings(rec, run)?;
            rec.log_static(
                EXPERIMENT_SUMMARY,
                &TextDocument::from_markdown(SUMMARY_PENDING),
            )?;
        }
        let mut file = outputs.file.map(|(rec, path)| FileOutput {
            rec,
            chunk_steps: outputs.file_chunk_steps,
            path,
            buffer: ColumnBuffer::new(),
            uncertainty: UncertaintyColumns::default(),
            oldest: None,
            steps: 0,
        });
        // A file that cannot take even the layout fails now, before the run starts.
        write_chunk_or_abandon(&mut file, Wait::ForWriter)?;
        Ok(Self {
            run: run.clone(),
            offsets,
            extents: scenery.is_none().then(PerTrack::default),
            bounds: scenery.map(|s| (s.bounds, s.floor)),
            transforms_logged: false,
            initial_world: None,
            last: None,
            framer: {
                let params = run.estimator.experiments.params;
                let mut framer = Framer::new(params);
                let scale = scenery.map_or(labels::default_scale(), |s| labels::scale(&s.bounds));
                framer.set_labels(scale, params.rot_deg);
                framer
            },
            uncertainty: UncertaintyLayer::default(),
            rows: RowWriter::default(),
            live: outputs.live,
            file,
            _web_server: outputs.web_server,
            web_history: outputs.web_history,
            saved: None,
            gt_label: None,
        })
    }

    /// Every stream: the live one and the file's.
    fn streams(&self) -> impl Iterator<Item = &RecordingStream> {
        self.live.iter().chain(self.file.as_ref().map(|f| &f.rec))
    }

    /// Logs the experiment tracks' transforms and the lesson's vectors (t, R·t, (R − I)·t) at
    /// sim time `t`, step `step`, on every stream.
    fn log_transforms(&self, t: f64, step: u64) -> anyhow::Result<()> {
        for rec in self.streams() {
            rec.set_duration_secs(TIMELINE_SIM_TIME, t);
            rec.set_time_sequence(TIMELINE_STEP, step as i64);
            style::log_experiment_transforms(rec, &self.run.estimator.experiments)?;
            reference::log_vectors(rec, &self.run.estimator.experiments)?;
            frames3d::log_chains(rec, &self.run.estimator.experiments)?;
        }
        Ok(())
    }

    /// The layout's framing again, for every path and offset seen or possible so far, and the
    /// grids to go with it.
    fn send_layout(&mut self, tracks: Option<&PerTrack<Rect>>) -> anyhow::Result<()> {
        self.framer
            .set_static_labels(reference::axis_label_places(tracks, self.initial_world));
        for rec in self.streams() {
            reference::log_grids(rec, tracks, self.initial_world)?;
            blueprint::send_framing(
                rec,
                blueprint::Framing {
                    tracks,
                    offsets: &self.offsets,
                    compare: self.run.compare,
                    check: self.run.check,
                },
            )?;
        }
        Ok(())
    }

    /// Handles on the live stream and the file's, for another sink to log into (it must let
    /// them go before this sink finishes, or the file is closed only when they go).
    pub fn stream_handles(&self) -> (Option<RecordingStream>, Option<RecordingStream>) {
        (self.live.clone(), self.file.as_ref().map(|f| f.rec.clone()))
    }

    /// GT's label as this sink places it, step by step (for `--compare`'s view).
    pub fn gt_label(&mut self) -> super::compare::SharedGtLabel {
        self.gt_label.get_or_insert_with(Default::default).clone()
    }

    /// What `--web`'s history for late joiners holds now (None without `--web`).
    pub fn web_history(&self) -> Option<super::lesson_server::HistoryStats> {
        self.web_history.as_ref().map(|p| p.stats())
    }

    /// What the file holds, once the sink has finished (None without a file, or before).
    pub fn saved_file(&self) -> Option<&SavedFile> {
        self.saved.as_ref()
    }
}

/// Room after the last step on both timelines: 3 % of the run (at least one step).
fn end_with_room(t: f64, step: u64) -> (f64, i64) {
    let room = (step as f64 * 0.03).ceil().max(1.0);
    let dt = if step > 0 { t / step as f64 } else { 0.0 };
    (t + room * dt, step as i64 + room as i64)
}

/// Without an arena, the labels' scale is recomputed from the paths' extents this often (steps).
const LABEL_RESCALE_EVERY: u64 = 100;

/// Margin around the paths when framing from data, metres.
const DATA_FRAME_MARGIN: f64 = 0.3;

/// Bounds per track from where the tracks went, with a margin; None before any step.
fn framing(extents: &PerTrack<Option<Rect>>) -> Option<PerTrack<Rect>> {
    extents.iter().all(|(_, e)| e.is_some()).then(|| {
        extents.map(|e| {
            e.expect("every track has an extent")
                .grow(DATA_FRAME_MARGIN)
        })
    })
}

impl Sink for RerunSink {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        if !self.transforms_logged {
            self.log_transforms(rec.t, rec.step)?;
            self.initial_world = Some(rec.initial_world);
            let bounds = self.bounds.map(|(b, _)| b);
            for stream in self.streams() {
                reference::log_grids(stream, bounds.as_ref(), self.initial_world)?;
                frames3d::log_initial(stream, rec.initial_world)?;
            }
            self.framer.set_static_labels(reference::axis_label_places(
                bounds.as_ref(),
                self.initial_world,
            ));
            self.transforms_logged = true;
        }
        let frame = self.framer.frame(rec);
        if let (Some(l), Some(Ok(mut shared))) =
            (&frame.labels, self.gt_label.as_ref().map(|g| g.lock()))
        {
            let bounds = self
                .bounds
                .map(|(b, _)| b)
                .or_else(|| self.extents.as_ref().and_then(framing));
            *shared = Some(super::compare::GtLabel {
                step: rec.step,
                place: l.tracks[Track::Gt],
                odo_place: l.tracks[Track::Odo],
                scale: labels::gt_odo_scale(bounds.as_ref()),
                statics: self.framer.static_labels().to_vec(),
            });
        }
        self.last = Some((rec.t, rec.step));
        let uncertain = self.uncertainty.frame(rec);
        if let Some(extents) = &mut self.extents {
            for (track, extent) in extents.iter_mut() {
                let p = glam::DVec2::from(track.drawn_point(rec));
                *extent = Some(extent.map_or(Rect::point(p), |r| r.include(p)));
            }
            // Without an arena the labels' scale follows where the paths went.
            if rec.step.is_multiple_of(LABEL_RESCALE_EVERY)
                && let Some(bounds) = framing(extents)
            {
                let scale = labels::scale(&bounds).max(labels::default_scale());
                let rot = self.run.estimator.experiments.params.rot_deg;
                self.framer.set_labels(scale, rot);
            }
        }
        if let Some(live) = &self.live {
            self.rows.write(live, &frame)?;
            uncertainty::write_row(live, &uncertain)?;
        }
        if let Some(file) = &mut self.file {
            file.buffer.push(&frame);
            file.uncertainty.push(&uncertain);
            file.steps += 1;
            let oldest = *file.oldest.get_or_insert_with(Instant::now);
            if file.buffer.len() >= file.chunk_steps || oldest.elapsed() >= FILE_CHUNK_MAX_AGE {
                // After a failure nothing more goes to this file; the live viewers still get
                // the summary.
                write_chunk_or_abandon(&mut self.file, Wait::No)?;
            }
        }
        Ok(())
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.framer.break_paths();
        self.uncertainty.break_paths();
        Ok(())
    }

    fn experiment_changed(&mut self, params: ExperimentParams, at: Position) -> anyhow::Result<()> {
        let experiments = params.transforms();
        self.run.estimator.experiments = experiments;
        self.framer.set_params(params);
        // E1–E3 of the whole run so far: one new transform per track, from this moment on.
        self.log_transforms(at.t, at.step)?;
        let note = format!(
            "ROT_DEG {} deg, TX {} m, TY {} m from step {}: (R - I)t = ({:.3}, {:.3}) m",
            params.rot_deg,
            params.tx,
            params.ty,
            at.step,
            experiments.predicted_offset().x,
            experiments.predicted_offset().y
        );
        let doc = TextDocument::from_markdown(describe(&self.run));
        for rec in self.streams() {
            rec.log(EXPERIMENT_CHANGES, &TextLog::new(note.clone()))?;
            rec.log_static(EXPERIMENT_DOC, &doc)?;
        }
        self.offsets.push(experiments.predicted_offset());
        // Where the paths can be now: with a known arena, the floor's images under the new
        // transforms too; without, the extents seen so far carried by them.
        if let Some((bounds, floor)) = &mut self.bounds {
            let new = track_bounds(*floor, &experiments);
            for (track, b) in bounds.iter_mut() {
                *b = b.union(new[track]);
            }
        }
        if let Some(extents) = &mut self.extents
            && let Some(odo) = extents[Track::Odo]
        {
            for (track, extent) in extents.iter_mut() {
                if let Some(m) = track.transform(&experiments) {
                    let corners = odo.corners();
                    for c in corners {
                        let p = (m * homogeneous(c)).truncate().truncate();
                        *extent = Some(extent.map_or(Rect::point(p), |r| r.include(p)));
                    }
                }
            }
        }
        let bounds = self.bounds.map(|(b, _)| b);
        let scale = bounds
            .as_ref()
            .or(self.extents.as_ref().and_then(framing).as_ref())
            .map_or(labels::default_scale(), labels::scale);
        self.framer.set_labels(scale, params.rot_deg);
        self.send_layout(bounds.as_ref())
    }

    fn finish(&mut self, summary: &RunSummary) -> anyhow::Result<()> {
        // Without a known arena the viewer framed the 2D views itself; now that the paths are
        // known, send the layout again with bounds that hold them (it replaces the first one).
        if let Some(extents) = &self.extents
            && let Some(bounds) = framing(extents)
        {
            self.send_layout(Some(&bounds))?;
        }
        // The ±180° lines reach the end of the run, and a little beyond: the plots show the
        // whole timeline, and without room after the last step the time axis's last label
        // (+1m, +2m …) is cut in half at the plot's edge.
        if let Some((t, step)) = self.last {
            let (t_end, step_end) = end_with_room(t, step);
            for rec in self.streams() {
                rec.set_duration_secs(TIMELINE_SIM_TIME, t);
                rec.set_time_sequence(TIMELINE_STEP, step as i64);
                super::live::log_yaw_limits(rec)?;
                rec.set_duration_secs(TIMELINE_SIM_TIME, t_end);
                rec.set_time_sequence(TIMELINE_STEP, step_end);
                super::live::log_yaw_limits(rec)?;
            }
        }
        // The summary has a view of its own in tab 4, next to the experiment's text.
        let table = TextDocument::from_markdown(summary.to_markdown());
        if let Some(live) = &self.live {
            if let Some((t, step)) = self.last {
                live.set_duration_secs(TIMELINE_SIM_TIME, t);
                live.set_time_sequence(TIMELINE_STEP, step as i64);
                self.rows.finish(live)?;
            }
            live.log_static(EXPERIMENT_SUMMARY, &table)?;
            // A viewer that went away must not hold the run: bounded wait.
            let _ = live.flush_with_timeout(Duration::from_secs(5));
        }
        if let Some(file) = &self.file {
            file.rec.log_static(EXPERIMENT_SUMMARY, &table)?;
        }
        write_chunk_or_abandon(&mut self.file, Wait::ForWriter)?;
        if let Some(file) = self.file.take() {
            // Dropping the last handle closes the file and writes its footer.
            drop(file.rec);
            let bytes = std::fs::metadata(&file.path).map(|m| m.len()).unwrap_or(0);
            self.saved = Some(SavedFile {
                path: file.path,
                records: file.steps,
                bytes,
            });
        }
        Ok(())
    }
}
