//! Exports: the trajectories as TUM or KITTI files and every step as one CSV table, for evo,
//! pandas and spreadsheets. A sink of `odolab run --export DIR`, and what `odolab export
//! RUN.rrd` writes from a recording (computed again from its raw measurements, see `replay`).
//!
//! - TUM (`gt.tum`, `odo.tum`, `e1.tum`, `e2.tum`, `e3.tum`): `t x y z qx qy qz qw` per line,
//!   t the simulated seconds since the run started (over every segment, so it only grows),
//!   z = 0, the yaw as a unit quaternion about z. E1–E3 are the odometry poses under R, T·R, R·T:
//!   their positions are E1–E3, their yaw the odometry's plus ROT_DEG.
//! - KITTI (`gt.txt`, … `e3.txt`, and `times.txt`): the 3×4 pose matrix [R | t] row by row.
//! - CSV (`steps.csv`): one row per step, a header naming every column with its unit.
//!
//! Numbers are written so that they read back as the very same f64 (Rust's shortest
//! round-trip form), never as `inf` or `NaN` (odolab's values are finite).

use crate::estimator::StepRecord;
use crate::frames::{ExperimentParams, Pose2, wrap_pi};
use crate::metrics::RunSummary;
use crate::pipeline::Sink;
use crate::steering::Position;
use clap::Args;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What `--format` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// gt.tum, odo.tum, e1.tum, e2.tum, e3.tum
    Tum,
    /// steps.csv
    Csv,
    /// gt.txt, odo.txt, e1.txt, e2.txt, e3.txt, times.txt
    Kitti,
}

/// `odolab run --export`: TUM and CSV.
pub const RUN_FORMATS: [Format; 2] = [Format::Tum, Format::Csv];

/// The five trajectories, in file order.
const TRACKS: [&str; 5] = ["gt", "odo", "e1", "e2", "e3"];

/// The CSV header: every column with its unit.
pub const CSV_HEADER: &str = "t_s,sim_time_s,step,segment,dt_s,\
odo_x_m,odo_y_m,odo_yaw_rad,gt_x_m,gt_y_m,gt_yaw_rad,\
err_x_m,err_y_m,err_yaw_rad,ape_trans_m,\
omega_l_rad_s,omega_r_rad_s,angle_l_rad,angle_r_rad,\
e1_x_m,e1_y_m,e2_x_m,e2_y_m,e3_x_m,e3_y_m,\
rot_deg,tx_m,ty_m";

/// A number as text that parses back to the same f64.
fn num(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        // −0 reads as 0 in every tool; "-0" only puzzles a reader.
        "0".to_owned()
    } else if !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The five poses of a record: GT, ODO, and E1–E3 (positions of the experiments, heading of
/// the odometry turned by ROT_DEG).
fn poses(rec: &StepRecord, params: ExperimentParams) -> [Pose2; 5] {
    let yaw = wrap_pi(rec.odo.yaw + params.rot_deg.to_radians());
    let e = |p: [f64; 2]| Pose2::new(p[0], p[1], yaw);
    [
        rec.gt,
        rec.odo,
        e(rec.experiments.e1),
        e(rec.experiments.e2),
        e(rec.experiments.e3),
    ]
}

struct Out {
    path: PathBuf,
    w: BufWriter<File>,
}

/// Writes the files of some formats into a directory, one record at a time.
pub struct ExportWriter {
    dir: PathBuf,
    tum: Vec<Out>,
    kitti: Vec<Out>,
    times: Option<Out>,
    csv: Option<Out>,
    rows: u64,
}

impl ExportWriter {
    /// Creates `dir` if needed and the files of `formats` in it (replacing older ones).
    pub fn create(dir: &Path, formats: &[Format]) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| {
            crate::error::bad_input(format!(
                "cannot create the export directory {}: {e}",
                dir.display()
            ))
        })?;
        let open = |name: &str| -> anyhow::Result<Out> {
            let path = dir.join(name);
            let f = File::create(&path).map_err(|e| {
                crate::error::bad_input(format!("cannot write {}: {e}", path.display()))
            })?;
            Ok(Out {
                path,
                w: BufWriter::new(f),
            })
        };
        let has = |f: Format| formats.contains(&f);
        let mut w = Self {
            dir: dir.to_owned(),
            tum: Vec::new(),
            kitti: Vec::new(),
            times: None,
            csv: None,
            rows: 0,
        };
        if has(Format::Tum) {
            for t in TRACKS {
                let mut o = open(&format!("{t}.tum"))?;
                writeln!(
                    o.w,
                    "# {t}: t x y z qx qy qz qw (t: simulated s since the start)"
                )?;
                w.tum.push(o);
            }
        }
        if has(Format::Kitti) {
            for t in TRACKS {
                w.kitti.push(open(&format!("{t}.txt"))?);
            }
            w.times = Some(open("times.txt")?);
        }
        if has(Format::Csv) {
            let mut o = open("steps.csv")?;
            writeln!(o.w, "{CSV_HEADER}")?;
            w.csv = Some(o);
        }
        Ok(w)
    }

    /// One record, of segment `segment`, computed with `params`.
    pub fn write(
        &mut self,
        rec: &StepRecord,
        segment: u64,
        params: ExperimentParams,
    ) -> anyhow::Result<()> {
        let t = num(rec.elapsed);
        let poses = poses(rec, params);
        for (o, p) in self.tum.iter_mut().zip(poses) {
            let (qz, qw) = (p.yaw / 2.0).sin_cos();
            writeln!(
                o.w,
                "{t} {} {} 0 0 0 {} {}",
                num(p.x),
                num(p.y),
                num(qz),
                num(qw)
            )?;
        }
        for (o, p) in self.kitti.iter_mut().zip(poses) {
            let (s, c) = p.yaw.sin_cos();
            let m = [c, -s, 0.0, p.x, s, c, 0.0, p.y, 0.0, 0.0, 1.0, 0.0];
            let line: Vec<String> = m.iter().map(|&v| num(v)).collect();
            writeln!(o.w, "{}", line.join(" "))?;
        }
        if let Some(o) = &mut self.times {
            writeln!(o.w, "{t}")?;
        }
        if let Some(o) = &mut self.csv {
            let s = &rec.sample;
            let e = &rec.experiments;
            let values = [
                rec.elapsed,
                rec.t,
                rec.step as f64,
                segment as f64,
                rec.dt,
                rec.odo.x,
                rec.odo.y,
                rec.odo.yaw,
                rec.gt.x,
                rec.gt.y,
                rec.gt.yaw,
                rec.error.x,
                rec.error.y,
                rec.error.yaw,
                crate::metrics::ape::translation_error(rec.odo, rec.gt),
                s.omega_l,
                s.omega_r,
                s.angle_l,
                s.angle_r,
                e.e1[0],
                e.e1[1],
                e.e2[0],
                e.e2[1],
                e.e3[0],
                e.e3[1],
                params.rot_deg,
                params.tx,
                params.ty,
            ];
            let line: Vec<String> = values.iter().map(|&v| num(v)).collect();
            writeln!(o.w, "{}", line.join(","))?;
        }
        self.rows += 1;
        Ok(())
    }

    /// Flushes every file; returns how many records each holds.
    pub fn finish(&mut self) -> anyhow::Result<u64> {
        let all = self
            .tum
            .iter_mut()
            .chain(self.kitti.iter_mut())
            .chain(self.times.iter_mut())
            .chain(self.csv.iter_mut());
        for o in all {
            o.w.flush()
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", o.path.display()))?;
        }
        Ok(self.rows)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// `odolab run --export DIR`: the writer as a sink, following segments and parameter changes.
pub struct ExportSink {
    writer: ExportWriter,
    segment: u64,
    params: ExperimentParams,
}

impl ExportSink {
    pub fn new(writer: ExportWriter, params: ExperimentParams) -> Self {
        Self {
            writer,
            segment: 0,
            params,
        }
    }

    pub fn writer(&self) -> &ExportWriter {
        &self.writer
    }
}

impl Sink for ExportSink {
    fn record(&mut self, rec: &StepRecord) -> anyhow::Result<()> {
        self.writer.write(rec, self.segment, self.params)
    }

    fn segment_break(&mut self) -> anyhow::Result<()> {
        self.segment += 1;
        Ok(())
    }

    fn experiment_changed(
        &mut self,
        params: ExperimentParams,
        _at: Position,
    ) -> anyhow::Result<()> {
        self.params = params;
        Ok(())
    }

    fn finish(&mut self, _summary: &RunSummary) -> anyhow::Result<()> {
        self.writer.finish().map(|_| ())
    }
}

/// `odolab export`'s flags.
#[derive(Debug, Clone, Args)]
pub struct ExportArgs {
    /// The recording (an .rrd written by `odolab run`)
    #[arg(value_name = "RUN.rrd")]
    pub recording: PathBuf,

    /// What to write: tum (gt.tum, odo.tum, e1–e3.tum), csv (steps.csv), kitti (gt.txt, …,
    /// times.txt); several comma-separated
    #[arg(long, value_enum, value_delimiter = ',', default_values = ["tum", "csv"])]
    pub format: Vec<Format>,

    /// The directory to write into (created if needed; files of the same names are replaced)
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// `odolab export RUN.rrd --format … --out DIR`: the run computed again from the recording's
/// raw measurements, written as `odolab run --export` would have.
pub fn command(args: &ExportArgs) -> anyhow::Result<u8> {
    let run = crate::recording::read_raw_run(&args.recording)?;
    let records = crate::replay::records(&run);
    let mut writer = ExportWriter::create(&args.out, &args.format)?;
    for r in &records {
        writer.write(&r.record, r.segment, r.params)?;
    }
    let rows = writer.finish()?;
    let steps = rows.saturating_sub(1);
    if let Some(why) = &run.cut_short {
        crate::outln!(
            "odolab: {} ends early ({}): it holds the initial state and {steps} steps",
            args.recording.display(),
            crate::untrusted::for_terminal(why)
        );
    }
    crate::outln!(
        "exported the initial state and {steps} steps of {} (odolab {}, integrator {}, input {}) to {}",
        args.recording.display(),
        run.odolab_version,
        run.integrator.name(),
        run.input.name(),
        writer.dir().display()
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_exactly() {
        for v in [
            0.0,
            1.0,
            0.1,
            1e-7,
            -3.3e-12,
            123456.789,
            1e20,
            f64::MIN_POSITIVE,
        ] {
            assert_eq!(num(v).parse::<f64>().unwrap().to_bits(), v.to_bits(), "{v}");
        }
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(1e-7), "1e-7");
    }

    #[test]
    fn the_header_names_every_column() {
        assert_eq!(CSV_HEADER.split(',').count(), 28);
    }
}
