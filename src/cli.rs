//! Command-line definitions and the commands.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use kinanim_core::LengthUnit;
use kinanim_io::ReadOptions;
use kinanim_kinematics::{Model, Options, PlaneSpec};
use kinanim_synth::SessionSpec;

use kinanim_ball::release::{Method, ReleaseOptions};
use kinanim_ball::{Gravity, Target, TargetPlane};
use kinanim_signal::trial::{AutoScope, Cleaning, Cutoff};
use kinanim_signal::Convention;

use kinanim_pipeline::analysis::{AnalyzeSettings, InputError, ReleaseSettings};
use kinanim_pipeline::batch::Batch;

/// Marker coordinates of a human movement into kinematics, ball flight and animation.
#[derive(Parser, Debug)]
#[command(name = "kinanim", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Planar kinematics of trials: segment lengths, signed joint angles, rotations, root motion.
    Analyze(AnalyzeArgs),
    /// Animation files: BVH, ASF+AMC, glTF binary (skinned arm, ball, target), or the processed
    /// markers as C3D or TRC.
    Export(ExportArgs),
    /// Rendered animation: the body, the ball and its flight, the target; GIF, MP4 or PNG frames.
    Render(RenderArgs),
    /// One self-contained HTML page: a viewer, angle plots, release tables, coordination.
    Report(ReportArgs),
    /// Coordination of release variables across throws, per practice block: ICRV, TNC, UCM.
    Coord(CoordArgs),
    /// Low-pass and differentiate one column of a numeric table (Pezzack's bar, a goniometer, an
    /// angle exported by another program): cutoff, filtered values, first and second derivatives.
    Filter(FilterArgs),
    /// What a file holds: markers, frames, rate, units, the plane, analog channels, and what each
    /// built-in model would match.
    Info(InfoArgs),
    /// Convert a trial between formats (by extension: .csv .txt .trc .c3d .kva, and .bvh as joint
    /// positions, in; .csv .trc .c3d out).
    Convert(ConvertArgs),
    /// Write a synthetic practice session of underhand throws, with ground truth.
    Synth(SynthArgs),
    /// Synthesize the built-in session, analyze every throw and print a summary.
    Demo(DemoArgs),
    /// Join the folders of a sharded `analyze` or `export` (`--shard I/N`) into what one
    /// unsharded run writes.
    Merge(MergeArgs),
}

#[derive(Args, Debug, Clone)]
pub struct ReadArgs {
    /// Sample rate in Hz; wins over the file's time column or stated rate.
    #[arg(long, value_name = "HZ", value_parser = parse_rate, allow_hyphen_values = true)]
    pub rate_hz: Option<f64>,
    /// Length unit of the file's coordinates when it does not say (or says wrongly).
    #[arg(long, value_parser = parse_unit, value_name = "mm|cm|m")]
    pub units: Option<LengthUnit>,
}

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Trial files (.csv .txt .trc .c3d) or folders of them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
    /// Write `<name>.json` and `<name>.angles.csv` per trial into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the analysis as JSON (one object, or an array for several files).
    #[arg(long)]
    pub json: bool,
    /// Analyse only shard I of N of the inputs (file k in shard k mod N + 1), into `--out`
    /// with a manifest; `kinanim merge` joins the shards' folders.
    #[arg(long, value_name = "I/N", requires = "out")]
    pub shard: Option<kinanim_pipeline::shard::Shard>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    Bvh,
    Asf,
    Glb,
    C3d,
    Trc,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutArg {
    /// One character, one animation clip per trial.
    Clips,
    /// Every trial's character on one spot, playing together.
    Overlay,
    /// Every trial's character in its own lane, in a row along z.
    SideBySide,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// Trial files (.csv .txt .trc .c3d) or folders of them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    /// What to write.
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// Output: a file (one input, or .glb holding every trial) or a folder (one file per trial).
    /// Default: the current folder, files named after the inputs (`kinanim.glb` for several).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// How several trials share one .glb.
    #[arg(long, value_enum, default_value = "overlay")]
    pub layout: LayoutArg,
    /// Also put a small sphere on every marker of the model (.glb).
    #[arg(long)]
    pub markers: bool,
    /// Export only shard I of N of the inputs into the `--out` folder, with a manifest (not
    /// for .glb, one file of every trial); `kinanim merge` joins the shards' folders.
    #[arg(long, value_name = "I/N", requires = "out")]
    pub shard: Option<kinanim_pipeline::shard::Shard>,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' folders (`analyze --shard` or `export --shard` outputs), every shard once.
    #[arg(required = true, value_name = "DIR")]
    pub shards: Vec<PathBuf>,
    /// Where the merged outputs go: the files one unsharded run writes, byte for byte.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// The analysis options shared by `analyze` and `export`.
#[derive(Args, Debug)]
pub struct AnalysisArgs {
    /// Marker model: `auto` (arm5, or ball for a file with a single marker), `arm5` (hip →
    /// shoulder → elbow → wrist → finger), `ball` (one marker: the one named ball, or the file's
    /// only marker; its track is the flight) or a TOML model file.
    #[arg(long, default_value = "auto", value_name = "auto|arm5|ball|PATH")]
    pub model: String,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Negate the horizontal: for data filmed from the thrower's left (target to the image's left).
    #[arg(long)]
    pub flip_x: bool,
    /// Negate the vertical: for image coordinates, whose y points down.
    #[arg(long)]
    pub flip_y: bool,
    /// Plane of the picture: `auto` (up as the file says — C3D POINT:Y_SCREEN or Z, TRC Y, a
    /// CSV's `# up=` — and right along the root's travel, or the chain's widest horizontal
    /// motion for a movement in place; planar data as they are), two lab axes `H,V` for the
    /// picture's right and up (`x,z`, `-y,z`, and on planar data `x,y` or `-x,y`), or `fit`
    /// for the least-squares plane of the chain's markers.
    #[arg(long, default_value = "auto", value_parser = parse_plane, value_name = "auto|H,V|fit", allow_hyphen_values = true)]
    pub plane: PlaneSpec,
    /// The body side to take the chain from when the file has both (labels with L/R, left/right
    /// prefixes or suffixes).
    #[arg(long, value_parser = parse_side, value_name = "left|right")]
    pub side: Option<kinanim_kinematics::Side>,
    #[command(flatten)]
    pub clean: CleanArgs,
    #[command(flatten)]
    pub release: ReleaseArgs,
}

impl AnalysisArgs {
    fn settings(&self) -> Result<AnalyzeSettings> {
        Ok(AnalyzeSettings {
            read: self.read.options()?,
            model: if self.model.eq_ignore_ascii_case("auto") { Model::arm5() } else { Model::load(&self.model)? },
            auto_model: self.model.eq_ignore_ascii_case("auto"),
            kinematics: Options { plane: self.plane, flip_x: self.flip_x, side: self.side, flip_y: self.flip_y },
            cleaning: self.clean.cleaning(),
            release: self.release.settings(),
        })
    }
}

#[derive(Args, Debug, Clone)]
pub struct CleanArgs {
    /// Smoothing: `none` (the paper's unfiltered angles), `auto` (Butterworth, Winter's residual
    /// analysis picks the cutoff), `gcv` (Woltring's quintic spline, smoothing chosen by
    /// generalized cross-validation) or a Butterworth cutoff in Hz.
    #[arg(long, default_value = "none", value_name = "auto|gcv|none|HZ")]
    pub filter: Cutoff,
    /// Cutoff convention: `winter` (the dual pass is −3 dB at the cutoff) or `plain` (scipy's
    /// filtfilt(butter(2, fc))).
    #[arg(long, default_value = "winter", value_name = "winter|plain")]
    pub filter_convention: Convention,
    /// With `--filter auto` or `gcv`: one cutoff (or λ) per coordinate or one per marker.
    #[arg(long, default_value = "coordinate", value_parser = parse_scope, value_name = "coordinate|marker")]
    pub cutoff_per: AutoScope,
    /// Fill gaps of up to this many frames with a cubic spline (0: fill nothing).
    #[arg(long, default_value_t = 0, value_name = "FRAMES", value_parser = ranged::<0, 1_000_000>, allow_hyphen_values = true)]
    pub max_gap: usize,
}

#[derive(Args, Debug, Clone)]
pub struct ReleaseArgs {
    /// The release frame (the last frame with the ball in hand), as numbered in the file.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub release_frame: Option<i64>,
    /// Find the release without a tracked ball: `finger`, the frame of the finger's peak speed.
    #[arg(long, value_parser = parse_release_from, value_name = "finger")]
    pub release_from: Option<ReleaseFrom>,
    /// Release estimator: `paper` (eqs. 4–5, corrected), `fit` (least-squares projectile through
    /// the ball) or `finger` (the finger's velocity). Default: fit with a tracked ball, else finger.
    #[arg(long, value_name = "paper|fit|finger")]
    pub release_method: Option<Method>,
    /// Frames after release the fit uses (frames R to R+K).
    #[arg(long, default_value_t = 10, value_name = "K", value_parser = ranged::<3, 1_000_000>, allow_hyphen_values = true)]
    pub fit_frames: usize,
    /// Gravity in the fit: fixed at 9.81 m/s² or free.
    #[arg(long, default_value = "fixed", value_parser = parse_gravity, value_name = "fixed|free")]
    pub gravity: Gravity,
    /// The target's centre `X,Y` in metres (lab frame): the outcome (miss) is measured there.
    /// Default: the target the file names (the built-in session's CSVs say `# target_m=5,1`),
    /// else none. Giving one makes the trial a throw (a release is searched for).
    #[arg(long, value_parser = parse_xy, value_name = "X,Y", allow_hyphen_values = true)]
    pub target: Option<[f64; 2]>,
    /// `vertical` (a wall at x = X; vertical miss) or `horizontal` (a floor at y = Y; horizontal miss).
    #[arg(long, default_value = "vertical", value_name = "vertical|horizontal")]
    pub target_plane: TargetPlane,
}

impl CleanArgs {
    fn cleaning(&self) -> Cleaning {
        Cleaning {
            cutoff: self.filter,
            convention: self.filter_convention,
            scope: self.cutoff_per,
            max_gap_frames: self.max_gap,
            unfiltered: Vec::new(),
        }
    }
}

impl ReleaseArgs {
    fn settings(&self) -> ReleaseSettings {
        ReleaseSettings {
            frame: self.release_frame,
            from_finger: self.release_from == Some(ReleaseFrom::Finger),
            target_plane: self.target_plane,
            options: ReleaseOptions {
                method: self.release_method,
                release_index: None,
                fit_frames: self.fit_frames,
                gravity: self.gravity,
                target: self.target.map(|t| Target { x_m: t[0], y_m: t[1], plane: self.target_plane }),
                sub_frame: true,
            },
        }
    }
}

/// Where a release is found when the trial tracks no ball.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReleaseFrom {
    Finger,
}

fn parse_release_from(s: &str) -> Result<ReleaseFrom, String> {
    match s.to_ascii_lowercase().as_str() {
        "finger" => Ok(ReleaseFrom::Finger),
        _ => Err(format!("{s:?}: expected finger")),
    }
}

fn parse_scope(s: &str) -> Result<AutoScope, String> {
    match s.to_ascii_lowercase().as_str() {
        "coordinate" => Ok(AutoScope::Coordinate),
        "marker" => Ok(AutoScope::Marker),
        _ => Err(format!("{s:?}: expected coordinate or marker")),
    }
}

fn parse_gravity(s: &str) -> Result<Gravity, String> {
    match s.to_ascii_lowercase().as_str() {
        "fixed" => Ok(Gravity::Fixed(kinanim_ball::G_M_PER_S2)),
        "free" => Ok(Gravity::Free),
        _ => Err(format!("{s:?}: expected fixed or free")),
    }
}

fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [a, b] => match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(x), Ok(y)) if x.is_finite() && y.is_finite() => Ok([x, y]),
            _ => Err(format!("{s:?}: expected two numbers X,Y in metres")),
        },
        _ => Err(format!("{s:?}: expected two numbers X,Y in metres")),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RenderLayoutArg {
    /// All trials in one picture, aligned at the release frame.
    Overlay,
    /// Each trial in its own panel.
    SideBySide,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorByArg {
    Trial,
    Block,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Trial files (.csv .txt .trc .c3d) or folders of them, in trial order.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    /// `X.gif` (at most 50 frames/s: faster data keep every 2nd, 3rd … frame), `X.mp4` (needs
    /// ffmpeg; the data's rate), `X.png` (one still, see --frame) or a folder for PNG frames.
    #[arg(long, value_name = "X.gif|X.mp4|X.png|DIR")]
    pub out: PathBuf,
    /// The frame of a .png still, as the first trial's file numbers it. Default: its release
    /// frame, or its middle frame without one.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub frame: Option<i64>,
    #[arg(long, value_enum, default_value = "overlay")]
    pub layout: RenderLayoutArg,
    /// One colour per trial or per practice block.
    #[arg(long, value_enum, default_value = "trial")]
    pub color_by: ColorByArg,
    /// Picture size, pixels.
    #[arg(long, default_value = "640x360", value_parser = parse_size, value_name = "WxH")]
    pub size: (u32, u32),
    /// Trials per practice block (for --color-by block).
    #[arg(long, default_value_t = 30, value_name = "N", value_parser = ranged::<1, 1_000_000>, allow_hyphen_values = true)]
    pub block: usize,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Trial files (.csv .txt .trc .c3d) or folders of them, in trial order.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    /// The HTML file to write.
    #[arg(long, default_value = "report.html", value_name = "FILE")]
    pub out: PathBuf,
    /// Trials per practice block.
    #[arg(long, default_value_t = 30, value_name = "N", value_parser = ranged::<3, 1_000_000>, allow_hyphen_values = true)]
    pub block: usize,
    /// Permutations for the coordination section's ICRV.
    #[arg(long, default_value_t = 1000, value_name = "K", value_parser = ranged::<1, 1_000_000>, allow_hyphen_values = true)]
    pub permutations: usize,
    /// The page's title and heading.
    #[arg(long, value_name = "TEXT")]
    pub title: Option<String>,
    /// One colour per trial or per practice block: `render` with the same choice gives every
    /// trial the same colour.
    #[arg(long, value_enum, default_value = "trial")]
    pub color_by: ColorByArg,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let err = || format!("{s:?}: expected WIDTHxHEIGHT in pixels, like 640x360");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(err)?;
    let (w, h) = (w.trim().parse::<u32>().map_err(|_| err())?, h.trim().parse::<u32>().map_err(|_| err())?);
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!("{s:?}: width and height must be 16 to 8192 pixels"));
    }
    Ok((w, h))
}

#[derive(Args, Debug)]
pub struct CoordArgs {
    /// Trial files (.csv .txt .trc .c3d) or folders of them, in trial order.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
    /// Trials per practice block.
    #[arg(long, default_value_t = 30, value_name = "N", value_parser = ranged::<3, 1_000_000>, allow_hyphen_values = true)]
    pub block: usize,
    /// Permutations for ICRV's surrogates.
    #[arg(long, default_value_t = 1000, value_name = "K", value_parser = ranged::<1, 1_000_000>, allow_hyphen_values = true)]
    pub permutations: usize,
    /// Seed of the permutations: the same seed, the same numbers.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub seed: u64,
    /// UCM in raw units (m/s, rad, m) instead of standardized variables.
    #[arg(long)]
    pub raw_units: bool,
    /// The tolerance cost's search box: shifts of at most this many SDs of each variable.
    #[arg(long, default_value_t = 3.0, value_name = "SD", value_parser = parse_bound_sd, allow_hyphen_values = true)]
    pub t_bound_sd: f64,
    /// Bootstrap resamples for the 95 % intervals of the ICRV and ΔV, and permutations for the
    /// first-versus-last comparison (0: no intervals).
    #[arg(long, default_value_t = 1000, value_name = "B", value_parser = parse_bootstrap, allow_hyphen_values = true)]
    pub bootstrap: usize,
    /// Runs of the covariation cost's pairwise swaps (fixed order, then seeded random orders).
    #[arg(long, default_value_t = 20, value_name = "N", value_parser = ranged::<1, 1000>, allow_hyphen_values = true)]
    pub c_restarts: usize,
    /// Bootstrap intervals for the T, N and C costs too (each of the B resamples runs the three
    /// searches: about B times slower).
    #[arg(long)]
    pub ci_costs: bool,
    /// Also every block's indices under each release estimator (paper, fit, finger): how much
    /// the coordination depends on how the release is estimated.
    #[arg(long)]
    pub sensitivity: bool,
    /// The release x in the result function: `own` (the default: each throw its own, so the
    /// analysed miss is the recorded miss) or `mean` (the block's mean for every throw, as
    /// before 0.2). Not with x among `--variables`.
    #[arg(long, value_name = "own|mean", value_parser = parse_hold_x)]
    pub hold_x: Option<kinanim_coord::HoldX>,
    /// The execution variables: `speed,angle,height` (the paper's) or `speed,angle,height,x`
    /// (the release x a fourth variable that T shifts, N shrinks and C re-pairs like the
    /// others; the ICRV is the same as with each throw's own x).
    #[arg(long, default_value = "speed,angle,height", value_name = "speed,angle,height[,x]", value_parser = parse_variables)]
    pub variables: kinanim_coord::Variables,
    /// Write session.csv, session.json, coord.json and the index plots (coord_icrv, coord_tnc,
    /// coord_ucm as .svg and .png) into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

#[derive(Args, Debug)]
pub struct FilterArgs {
    /// A blank- or tab-separated table with a header line (.txt .tsv .dat), or Kinovea's angular
    /// or linear kinematics export (.csv: `"Time (ms)"`, then one column per angle or track).
    pub input: PathBuf,
    /// The column to filter (its header name, case-insensitive).
    #[arg(long, value_name = "NAME")]
    pub column: String,
    /// The time column, seconds: it gives the rate (default: a column named time or t).
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// Sample rate in Hz, when the table has no time column.
    #[arg(long, value_name = "HZ", value_parser = parse_rate, allow_hyphen_values = true)]
    pub rate_hz: Option<f64>,
    /// `auto` (Butterworth at the cutoff of Winter's residual analysis), `gcv` (Woltring's
    /// quintic spline by generalized cross-validation; derivatives from the spline), `none` or a
    /// Butterworth cutoff in Hz.
    #[arg(long, default_value = "auto", value_name = "auto|gcv|none|HZ")]
    pub filter: Cutoff,
    /// Cutoff convention: `winter` or `plain`.
    #[arg(long, default_value = "winter", value_name = "winter|plain")]
    pub filter_convention: Convention,
    /// A column holding the true (or measured) second derivative: prints the RMS error of the
    /// filtered second derivative against it, and of the unfiltered one.
    #[arg(long, value_name = "NAME")]
    pub compare_acceleration: Option<String>,
    /// Write `time_s,raw,filtered,velocity,acceleration` as CSV here (`-`: to standard output,
    /// instead of the summary).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// Trial files (.csv .txt .trc .c3d).
    #[arg(required = true, value_name = "FILE")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Also say what this model (a TOML file, or arm5 / ball) would match.
    #[arg(long, value_name = "PATH")]
    pub model: Option<String>,
    /// Print JSON (one object, or an array for several files).
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    /// Input trial (.csv .txt .trc .c3d).
    pub input: PathBuf,
    /// Output trial (.csv, .trc or .c3d).
    pub output: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Number of throws.
    #[arg(long, default_value_t = 150, value_parser = ranged::<1, 10_000>, allow_hyphen_values = true)]
    pub trials: usize,
    /// Random seed: the same seed gives the same bytes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Digitizing noise, SD in millimetres (0 for noiseless).
    #[arg(long, default_value_t = 3.0, value_parser = parse_noise_mm)]
    pub noise_mm: f64,
    /// Output folder.
    #[arg(long, default_value = "kinanim-session")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, default_value = "kinanim-demo")]
    pub out: PathBuf,
    /// Random seed of the session.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also the coordination under each release estimator, and the ICRV's attenuation by
    /// digitizing noise (the session re-digitized at 0, 1, 3 and 5 mm): printed and written to
    /// sensitivity.json.
    #[arg(long)]
    pub sensitivity: bool,
}

fn parse_hold_x(s: &str) -> Result<kinanim_coord::HoldX, String> {
    match s {
        "own" => Ok(kinanim_coord::HoldX::Own),
        "mean" => Ok(kinanim_coord::HoldX::Mean),
        _ => Err(format!("{s:?}: expected own or mean")),
    }
}

fn parse_variables(s: &str) -> Result<kinanim_coord::Variables, String> {
    let names: Vec<String> = s.split(',').map(|v| v.trim().to_ascii_lowercase()).collect();
    match names.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["speed", "angle", "height"] => Ok(kinanim_coord::Variables::SpeedAngleHeight),
        ["speed", "angle", "height", "x"] => Ok(kinanim_coord::Variables::WithX),
        _ => Err(format!("{s:?}: expected speed,angle,height or speed,angle,height,x")),
    }
}

fn parse_unit(s: &str) -> Result<LengthUnit, String> {
    LengthUnit::parse(s).ok_or_else(|| format!("unknown unit {s:?}; expected mm, cm or m"))
}

/// A whole number in `LO..=HI` (the range every count option states, checked before any work is
/// sized by it).
/// Creates an output folder (and its parents). An existing non-folder there fails as an output
/// failure (exit 1, like any other that is not the input's fault), saying what is in the way.
fn create_folder(path: &Path) -> Result<()> {
    if path.exists() && !path.is_dir() {
        anyhow::bail!("{}: cannot create folder: a file is in the way", path.display());
    }
    std::fs::create_dir_all(path).with_context(|| format!("{}: cannot create folder", path.display()))
}

/// Bootstrap resamples: 0 (no intervals) or 100 to 100 000 (fewer give no 95 % interval worth
/// printing: its ends are the 3rd and the 97th of 100 values at best).
fn parse_bootstrap(s: &str) -> Result<usize, String> {
    match s.trim().parse::<u64>() {
        Ok(0) => Ok(0),
        Ok(v) if (100..=100_000).contains(&v) => Ok(v as usize),
        _ => Err("expected 0 (no intervals) or a whole number from 100 to 100000".into()),
    }
}

fn ranged<const LO: u64, const HI: u64>(s: &str) -> Result<usize, String> {
    match s.trim().parse::<u64>() {
        Ok(v) if (LO..=HI).contains(&v) => usize::try_from(v).map_err(|_| format!("{v} is too large here")),
        _ => Err(format!("{s:?}: expected a whole number from {LO} to {HI}")),
    }
}

/// A sample rate: 0.001 Hz to 1 MHz ([`kinanim_core::SAMPLE_RATE_RANGE_HZ`]).
fn parse_rate(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if kinanim_core::SAMPLE_RATE_RANGE_HZ.contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a sample rate from 0.001 to 1000000 Hz")),
    }
}

/// Digitizing noise: 0 to 1000 mm.
fn parse_noise_mm(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=1000.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a noise SD from 0 to 1000 mm")),
    }
}

/// A search bound in SDs: 0 to 100.
fn parse_bound_sd(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (0.0..=100.0).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected a bound from 0 to 100 SD")),
    }
}

fn parse_side(s: &str) -> Result<kinanim_kinematics::Side, String> {
    match s.to_ascii_lowercase().as_str() {
        "left" | "l" => Ok(kinanim_kinematics::Side::Left),
        "right" | "r" => Ok(kinanim_kinematics::Side::Right),
        _ => Err(format!("{s:?}: expected left or right")),
    }
}

fn parse_plane(s: &str) -> Result<PlaneSpec, String> {
    s.parse::<PlaneSpec>().map_err(|e| e.to_string())
}

impl ReadArgs {
    fn options(&self) -> Result<ReadOptions> {
        if let Some(r) = self.rate_hz {
            if !(r.is_finite() && r > 0.0) {
                anyhow::bail!(InputError::Usage {
                    path: PathBuf::from("--rate-hz"),
                    message: format!("{r} is not a positive rate")
                });
            }
        }
        Ok(ReadOptions { rate_hz: self.rate_hz, units: self.units })
    }
}

/// Whether an error is the input's fault (exit code 2) rather than ours (exit code 1).
pub fn is_input_error(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<InputError>().is_some()
            || c.downcast_ref::<kinanim_io::ReadError>().is_some()
            || c.downcast_ref::<kinanim_kinematics::ModelError>().is_some()
            || c.downcast_ref::<kinanim_coord::CoordError>().is_some()
            || c.downcast_ref::<kinanim_pipeline::shard::MergeError>().is_some_and(|m| {
                !matches!(m, kinanim_pipeline::shard::MergeError::Write(_))
            })
            // What a .glb cannot hold is the input's doing (1e300 coordinates, a rate of 1e-300,
            // skeletons that differ in a clips layout); only a failed serialisation is ours.
            || c.downcast_ref::<kinanim_export::GltfError>().is_some_and(|g| {
                !matches!(g, kinanim_export::GltfError::Json(_) | kinanim_export::GltfError::TooLarge)
            })
            || c.downcast_ref::<kinanim_render::anim::RenderError>().is_some_and(|r| {
                matches!(r, kinanim_render::anim::RenderError::NoFrames | kinanim_render::anim::RenderError::Size { .. })
            })
            || c.downcast_ref::<kinanim_io::WriteError>().is_some_and(|w| {
                matches!(
                    w,
                    kinanim_io::WriteError::WouldOverwriteInput { .. }
                        | kinanim_io::WriteError::NotRegular { .. }
                        | kinanim_io::WriteError::TwoWriters { .. }
                        | kinanim_io::WriteError::Unsupported { .. }
                        | kinanim_io::WriteError::UnknownFormat { .. }
                )
            })
    })
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Analyze(a) => analyze(a),
        Command::Export(e) => export(e),
        Command::Coord(c) => coord(c),
        Command::Render(r) => render(r),
        Command::Report(r) => report(r),
        Command::Convert(c) => convert(c),
        Command::Info(i) => info(i),
        Command::Filter(f) => filter_table(f),
        Command::Synth(s) => synth(s),
        Command::Demo(d) => demo(d),
        Command::Merge(m) => merge(m),
    }
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    kinanim_io::write_atomic(path, &kinanim_pipeline::json_file(value)?)?;
    Ok(())
}

fn analyze(args: AnalyzeArgs) -> Result<()> {
    if let (Some(_), Some(out)) = (args.shard, &args.out) {
        drop_stale_manifest(out)?;
    }
    let settings = args.analysis.settings()?;
    // Everything is computed before anything is written: a bad file alone leaves no output; in a
    // batch the good files are written and the bad ones listed at the end.
    let batch = analyze_shard(&args.inputs, &settings, args.shard)?;
    let analyses = &batch.analyses;
    if let Some(out) = &args.out {
        let mut outputs = Vec::new();
        for a in analyses.iter() {
            let name = batch.output_name(&a.path);
            let shown = a.path.display().to_string();
            outputs.push((out.join(format!("{}.json", name.display())), shown.clone()));
            outputs.push((out.join(format!("{}.angles.csv", name.display())), shown));
        }
        outputs.push((out.join("session_summary.csv"), "the session summary".to_string()));
        kinanim_pipeline::inputs::check_outputs(&batch.files, &args.analysis.model, &outputs)?;
        // The folder even when no trial analyses (a shard whose files all failed writes its
        // summary rows).
        create_folder(out)?;
        for (k, a) in analyses.iter().enumerate() {
            let (json_path, csv_path) = (&outputs[2 * k].0, &outputs[2 * k + 1].0);
            if let Some(parent) = json_path.parent() {
                create_folder(parent)?;
            }
            write_json(json_path, &a.report())?;
            kinanim_io::write_atomic(csv_path, a.angles_csv().as_bytes())?;
        }
        let rows = kinanim_pipeline::batch::summary_rows(&batch);
        kinanim_io::write_atomic(
            &out.join("session_summary.csv"),
            kinanim_pipeline::batch::summary_text(&rows).as_bytes(),
        )?;
        if let Some(shard) = args.shard {
            let written: Vec<PathBuf> = outputs[..2 * analyses.len()].iter().map(|o| o.0.clone()).collect();
            let summary = kinanim_pipeline::shard::SummaryPart {
                file: "session_summary.csv".into(),
                header: kinanim_pipeline::batch::SUMMARY_HEADER.into(),
                rows,
            };
            write_manifest(out, "analyze", shard, &batch, &written, Some(summary))?;
        }
    }
    if args.json {
        let reports: Vec<_> = analyses.iter().map(|a| a.report()).collect();
        let text = if reports.len() == 1 {
            serde_json::to_string_pretty(&reports[0])?
        } else {
            serde_json::to_string_pretty(&reports)?
        };
        outln!("{text}");
    } else {
        for a in analyses.iter() {
            out!("{}", kinanim_pipeline::text::summary(a));
        }
        if let Some(out) = &args.out {
            let n = analyses.len();
            outln!("wrote {n} trial {} to {}", if n == 1 { "analysis" } else { "analyses" }, out.display());
        }
    }
    finish(&batch)
}

fn gltf_layout(layout: LayoutArg) -> kinanim_export::gltf::Layout {
    match layout {
        LayoutArg::Clips => kinanim_export::gltf::Layout::Clips,
        LayoutArg::Overlay => kinanim_export::gltf::Layout::Overlay,
        LayoutArg::SideBySide => kinanim_export::gltf::Layout::SideBySide,
    }
}

fn export(args: ExportArgs) -> Result<()> {
    use kinanim_pipeline::export::{ExportError, ExportFormat as F};
    if let (Some(_), Some(out)) = (args.shard, &args.out) {
        drop_stale_manifest(out)?;
    }
    let settings = args.analysis.settings()?;
    if args.shard.is_some() && args.format == ExportFormat::Glb {
        anyhow::bail!(InputError::Usage {
            path: "--shard".into(),
            message: "a .glb holds every trial in one file: export it from the whole session, not by shards".into()
        });
    }
    let shard_into_file = args.out.as_ref().and_then(|o| o.extension()).is_some_and(|e| !e.is_empty());
    if args.shard.is_some() && shard_into_file {
        anyhow::bail!(InputError::Usage {
            path: "--out".into(),
            message: "with --shard, --out is a folder (each shard writes its trials and a manifest there)".into()
        });
    }
    let batch = analyze_shard(&args.inputs, &settings, args.shard)?;
    let options = kinanim_pipeline::export::ExportOptions {
        format: match args.format {
            ExportFormat::Bvh => F::Bvh,
            ExportFormat::Asf => F::Asf,
            ExportFormat::Glb => F::Glb,
            ExportFormat::C3d => F::C3d,
            ExportFormat::Trc => F::Trc,
        },
        layout: gltf_layout(args.layout),
        markers: args.markers,
        out: args.out.clone(),
    };
    // Everything is built before anything is written; each error keeps its own kind.
    let exports = kinanim_pipeline::export::build_exports(&batch, &options).map_err(|e| match e {
        ExportError::Input(e) => anyhow::Error::from(e),
        ExportError::Gltf(e) => e.into(),
        ExportError::Write(e) => e.into(),
    })?;
    for w in &exports.warnings {
        eprintln!("kinanim: warning: {}", crate::printable(w));
    }
    if !exports.folder.as_os_str().is_empty() {
        create_folder(&exports.folder)?;
    }
    let ext = options.format.extension();
    let planned: Vec<(PathBuf, String)> =
        exports.files.iter().map(|(p, _)| (p.clone(), format!("the .{ext} export"))).collect();
    kinanim_pipeline::inputs::check_outputs(&batch.files, &args.analysis.model, &planned)?;
    for (path, bytes) in &exports.files {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            create_folder(parent)?;
        }
        kinanim_io::write_atomic(path, bytes)?;
        outln!("wrote {}", path.display());
    }
    if let (Some(shard), Some(out)) = (args.shard, &args.out) {
        let written: Vec<PathBuf> = exports.files.iter().map(|f| f.0.clone()).collect();
        write_manifest(out, "export", shard, &batch, &written, None)?;
    }
    finish(&batch)
}

/// Analyses the inputs (or one shard of them) with one progress bar and prints the warnings;
/// when every file failed (in an unsharded run), lists them and stops.
fn analyze_batch(inputs: &[PathBuf], settings: &AnalyzeSettings) -> Result<Batch> {
    analyze_shard(inputs, settings, None)
}

fn analyze_shard(
    inputs: &[PathBuf],
    settings: &AnalyzeSettings,
    shard: Option<kinanim_pipeline::shard::Shard>,
) -> Result<Batch> {
    let files = kinanim_pipeline::inputs::expand_inputs(inputs)?;
    let selected = kinanim_pipeline::shard::selection(&files, shard);
    let bar = crate::pictures::progress(selected.len() as u64, "analyze");
    let batch = match shard {
        None => kinanim_pipeline::batch::analyze_batch(files, settings, &|| bar.inc(1))?,
        Some(_) => kinanim_pipeline::batch::analyze_part(files, &selected, settings, &|| bar.inc(1)),
    };
    bar.finish_and_clear();
    for a in batch.analyses.iter() {
        for w in a.warnings() {
            eprintln!("kinanim: warning: {}: {}", a.path.display(), crate::printable(&w));
        }
    }
    // A shard whose files all failed still writes its summary rows for the merge.
    if batch.analyses.is_empty() && shard.is_none() {
        finish(&batch)?;
        anyhow::bail!("no trial files to analyse");
    }
    Ok(batch)
}

/// The command line without the program, `--shard I/N` and `--out DIR`: what shards of one run
/// share.
fn run_options() -> Vec<String> {
    let mut out = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--shard" | "--out" => {
                args.next();
            }
            s if s.starts_with("--shard=") || s.starts_with("--out=") => {}
            _ => out.push(a),
        }
    }
    out
}

/// A shard's folder loses a previous run's manifest before anything is analysed, so a shard that
/// fails half-way cannot be merged as if it had finished.
fn drop_stale_manifest(out: &Path) -> Result<()> {
    let m = out.join(kinanim_pipeline::shard::MANIFEST);
    match std::fs::remove_file(&m) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(anyhow::anyhow!("{}: cannot remove the old manifest: {e}", m.display())),
    }
}

/// A shard's manifest, written last into its folder.
fn write_manifest(
    out: &Path,
    command: &str,
    shard: kinanim_pipeline::shard::Shard,
    batch: &Batch,
    outputs: &[PathBuf],
    summary: Option<kinanim_pipeline::shard::SummaryPart>,
) -> Result<()> {
    let outputs = outputs
        .iter()
        .map(|p| {
            kinanim_pipeline::shard::relative(p, out).ok_or_else(|| InputError::Usage {
                path: p.clone(),
                message: "a shard's output names must be UTF-8 (the manifest is JSON)".into(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let manifest = kinanim_pipeline::shard::Manifest {
        kinanim_shard: 1,
        command: command.into(),
        options: run_options(),
        shard: shard.index(),
        of: shard.of(),
        inputs: batch.files.iter().map(|f| f.display().to_string()).collect(),
        outputs,
        summary,
    };
    write_json(&out.join(kinanim_pipeline::shard::MANIFEST), &manifest)
}

fn merge(args: MergeArgs) -> Result<()> {
    let merged = kinanim_pipeline::shard::merge(&args.shards)?;
    let planned: Vec<(PathBuf, String)> =
        merged.files.iter().map(|(p, _)| (args.out.join(p), "the merged outputs".to_string())).collect();
    // The shards' own files and the run's inputs are inputs here: never overwritten.
    let mut inputs: Vec<PathBuf> = merged.inputs.iter().map(PathBuf::from).collect();
    for d in &args.shards {
        inputs.push(d.join(kinanim_pipeline::shard::MANIFEST));
        inputs.extend(merged.files.iter().map(|(p, _)| d.join(p)).filter(|p| p.exists()));
    }
    kinanim_io::check_outputs(&inputs, &planned).map_err(InputError::Output)?;
    create_folder(&args.out)?;
    for (rel, bytes) in &merged.files {
        let path = args.out.join(rel);
        if let Some(parent) = path.parent() {
            create_folder(parent)?;
        }
        kinanim_io::write_atomic(&path, bytes)?;
    }
    outln!(
        "merged {} shards of `{}`: {} files into {}",
        merged.shards,
        merged.command,
        merged.files.len(),
        args.out.display()
    );
    Ok(())
}

/// After a batch's outputs are written: lists the failures and makes the exit code non-zero.
fn finish(batch: &Batch) -> Result<()> {
    for (_, e) in &batch.failures {
        eprintln!("kinanim: error: {}", crate::printable(&e.to_string().replace('\n', " ")));
    }
    Ok(batch.outcome()?)
}

fn color_by(arg: ColorByArg) -> kinanim_render::ColorBy {
    match arg {
        ColorByArg::Trial => kinanim_render::ColorBy::Trial,
        ColorByArg::Block => kinanim_render::ColorBy::Block,
    }
}

fn render_options(
    size: (u32, u32),
    layout: RenderLayoutArg,
    color_by_arg: ColorByArg,
) -> kinanim_render::raster::RenderOptions {
    kinanim_render::raster::RenderOptions {
        width_px: size.0,
        height_px: size.1,
        layout: match layout {
            RenderLayoutArg::Overlay => kinanim_render::raster::Layout::Overlay,
            RenderLayoutArg::SideBySide => kinanim_render::raster::Layout::SideBySide,
        },
        color_by: color_by(color_by_arg),
        ..kinanim_render::raster::RenderOptions::default()
    }
}

fn render(args: RenderArgs) -> Result<()> {
    let settings = args.analysis.settings()?;
    let mut target = crate::pictures::RenderTarget::from_path(&args.out)?;
    if let crate::pictures::RenderTarget::Mp4(_) = target {
        if args.size.0 % 2 == 1 || args.size.1 % 2 == 1 {
            anyhow::bail!(InputError::Usage {
                path: "--size".into(),
                message: "MP4 needs an even width and height".into()
            });
        }
    }
    let batch = analyze_batch(&args.inputs, &settings)?;
    let analyses = &batch.analyses;
    let session = kinanim_pipeline::view::session_view(analyses, args.block)?;
    let opts = render_options(args.size, args.layout, args.color_by);
    if let crate::pictures::RenderTarget::Still(_, k) = &mut target {
        let first = &analyses[0];
        let index = match args.frame {
            Some(f) => first.trial.frame_numbers.iter().position(|&n| n == f).ok_or_else(|| InputError::Usage {
                path: "--frame".into(),
                message: format!(
                    "{f} is not a frame of {} (frames {} to {})",
                    first.path.display(),
                    first.trial.frame_numbers.first().copied().unwrap_or(0),
                    first.trial.frame_numbers.last().copied().unwrap_or(0)
                ),
            })?,
            None => first.release.as_ref().map_or(first.trial.n_frames() / 2, |r| r.index),
        };
        *k = kinanim_render::raster::output_frame(&session, 0, index);
    }
    let planned: Vec<(PathBuf, String)> = match &target {
        crate::pictures::RenderTarget::Frames(dir) => {
            let n = kinanim_render::raster::frame_count(&session, &opts);
            let digits = n.to_string().len().max(4);
            (1..=n).map(|k| (dir.join(format!("frame_{k:0digits$}.png")), "the frames".to_string())).collect()
        }
        _ => vec![(args.out.clone(), "the picture".to_string())],
    };
    kinanim_pipeline::inputs::check_outputs(&batch.files, &args.analysis.model, &planned)?;
    let written = crate::pictures::render_to(&session, &opts, &target)?;
    match written.as_slice() {
        [one] => outln!("wrote {}", one.display()),
        many => outln!("wrote {} frames to {}", many.len(), args.out.display()),
    }
    finish(&batch)
}

fn report(args: ReportArgs) -> Result<()> {
    let settings = args.analysis.settings()?;
    let batch = analyze_batch(&args.inputs, &settings)?;
    let analyses = &batch.analyses;
    let session = kinanim_pipeline::view::session_view(analyses, args.block)?;
    let mut options = kinanim_render::report::ReportOptions { color_by: color_by(args.color_by), ..Default::default() };
    if let Some(title) = &args.title {
        options.title = title.clone();
    }
    let (section, warnings) = kinanim_pipeline::view::coordination_section(analyses, args.block, args.permutations);
    for w in warnings {
        eprintln!("kinanim: warning: {w}");
    }
    options.extra_sections.extend(section);
    kinanim_pipeline::inputs::check_outputs(
        &batch.files,
        &args.analysis.model,
        &[(args.out.clone(), "the report".to_string())],
    )?;
    let html = kinanim_render::report::report_html(&session, &options);
    kinanim_io::write_atomic(&args.out, html.as_bytes())?;
    outln!("wrote {} ({} trials); open it in a browser", args.out.display(), session.trials.len());
    finish(&batch)
}

fn coord(args: CoordArgs) -> Result<()> {
    if args.block < 3 {
        anyhow::bail!(InputError::Usage {
            path: "--block".into(),
            message: format!("{} trials per block; need at least 3", args.block)
        });
    }
    let settings = args.analysis.settings()?;
    let batch = analyze_batch(&args.inputs, &settings)?;
    let analyses = &batch.analyses;
    let options = kinanim_coord::CoordOptions {
        per_block: args.block,
        permutations: args.permutations,
        seed: args.seed,
        standardize: !args.raw_units,
        t_bound_sd: args.t_bound_sd,
        c_restarts: args.c_restarts,
        bootstrap: args.bootstrap,
        ci_costs: args.ci_costs,
        hold_x: args.hold_x.unwrap_or_default(),
        variables: args.variables,
        ..kinanim_coord::CoordOptions::default()
    };
    if args.variables == kinanim_coord::Variables::WithX && args.hold_x.is_some() {
        anyhow::bail!(InputError::Usage {
            path: "--hold-x".into(),
            message: "x is one of --variables, so it is permuted, not held: give one or the other".into()
        });
    }
    let kinanim_pipeline::session::Coordination { rows, blocks, skipped, options } =
        kinanim_pipeline::session::coordination(analyses, options)?;
    for w in kinanim_pipeline::session::coordination_warnings(&skipped, args.block) {
        eprintln!("kinanim: warning: {w}");
    }
    let mut json = kinanim_pipeline::session::coord_json(&rows, &blocks, &skipped, &options);
    if args.sensitivity {
        json.sensitivity = Some(kinanim_pipeline::session::estimator_sensitivity(analyses, &options));
    }
    if let Some(out) = &args.out {
        let mut planned: Vec<(PathBuf, String)> =
            ["session.csv", "session.json", "coord.json"].iter().map(|n| (out.join(n), n.to_string())).collect();
        let plots = kinanim_pipeline::view::coord_plots(&blocks);
        for (name, _) in &plots {
            for e in ["svg", "png"] {
                planned.push((out.join(format!("{name}.{e}")), format!("{name}.{e}")));
            }
        }
        kinanim_pipeline::inputs::check_outputs(&batch.files, &args.analysis.model, &planned)?;
        create_folder(out)?;
        kinanim_io::write_atomic(&out.join("session.csv"), kinanim_pipeline::session::session_csv(&rows).as_bytes())?;
        write_json(&out.join("session.json"), &rows)?;
        write_json(&out.join("coord.json"), &json)?;
        for (name, p) in &plots {
            kinanim_io::write_atomic(&out.join(format!("{name}.svg")), p.to_svg().as_bytes())?;
            let (w, h) = kinanim_render::plot::SVG_SIZE;
            kinanim_io::write_atomic(&out.join(format!("{name}.png")), &p.to_png(w, h))?;
        }
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        outln!(
            "{} throws, {} per block; {}; ICRV with {} permutations (seed {}); UCM on {}",
            rows.len(),
            args.block,
            match (args.variables, options.hold_x) {
                (kinanim_coord::Variables::WithX, _) => "release x a fourth variable (--variables …,x)",
                (_, kinanim_coord::HoldX::Own) => "each throw from its own release x",
                (_, kinanim_coord::HoldX::Mean) => "release x held at each block's mean (--hold-x mean)",
            },
            args.permutations,
            args.seed,
            json.ucm_variables
        );
        out!("{}", kinanim_pipeline::session::block_table(&blocks));
        out!("{}", kinanim_pipeline::session::details_text(&json));
        if let Some(runs) = &json.sensitivity {
            outln!("  the same under each release estimator (no bootstrap):");
            out!("{}", kinanim_pipeline::session::sensitivity_text(runs));
        }
        if let Some(out) = &args.out {
            outln!(
                "wrote session.csv, session.json, coord.json and the index plots (coord_*.svg, .png) to {}",
                out.display()
            );
        }
    }
    finish(&batch)
}

fn filter_table(args: FilterArgs) -> Result<()> {
    let options = kinanim_pipeline::column::ColumnOptions {
        column: args.column.clone(),
        time_column: args.time_column.clone(),
        rate_hz: args.rate_hz,
        cutoff: args.filter,
        convention: args.filter_convention,
        compare_acceleration: args.compare_acceleration.clone(),
    };
    let to_stdout = args.out.as_deref() == Some(Path::new("-"));
    if to_stdout && args.json {
        anyhow::bail!(InputError::Usage {
            path: "--out -".into(),
            message: "the table and --json would both go to standard output: give --out a file name".into()
        });
    }
    let r = kinanim_pipeline::column::filter_column(&args.input, &options)?;
    for w in &r.warnings {
        eprintln!("kinanim: warning: {}: {}", args.input.display(), crate::printable(w));
    }
    if let Some(out) = &args.out {
        if to_stdout {
            out!("{}", r.csv());
            return Ok(());
        }
        kinanim_pipeline::inputs::check_outputs(
            std::slice::from_ref(&args.input),
            "arm5",
            &[(out.clone(), "the filtered table".to_string())],
        )?;
        kinanim_io::write_atomic(out, r.csv().as_bytes())?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&r.json)?);
        return Ok(());
    }
    out!("{}", r.text());
    if let (Some(a), Some(u)) = (r.json.acceleration_rms_error, r.json.unfiltered_acceleration_rms_error) {
        outln!(
            "  second derivative against {:?}: RMS error {a:.4} (unfiltered {u:.4})",
            args.compare_acceleration.as_deref().unwrap_or("")
        );
    }
    if let Some(out) = &args.out {
        outln!("wrote {}", out.display());
    }
    Ok(())
}

fn info(args: InfoArgs) -> Result<()> {
    let read = args.read.options()?;
    let extra = args.model.as_deref().map(Model::load).transpose()?;
    let infos: Vec<kinanim_pipeline::info::InfoJson> = args
        .inputs
        .iter()
        .map(|p| kinanim_pipeline::info::info_of(p, &read, extra.as_ref()))
        .collect::<Result<_, _>>()?;
    if args.json {
        let text = if infos.len() == 1 {
            serde_json::to_string_pretty(&infos[0])?
        } else {
            serde_json::to_string_pretty(&infos)?
        };
        outln!("{text}");
        return Ok(());
    }
    for i in &infos {
        out!("{}", kinanim_pipeline::info::text(i));
    }
    Ok(())
}

fn convert(args: ConvertArgs) -> Result<()> {
    let trial = kinanim_pipeline::inputs::read_any(&args.input, &args.read.options()?)?;
    for w in &trial.warnings {
        eprintln!("kinanim: warning: {}: {}", args.input.display(), crate::printable(w));
    }
    let to_trc = kinanim_io::Format::from_path(&args.output) == Some(kinanim_io::Format::Trc);
    if let (true, Some((up, _))) = (to_trc, &trial.up_axis) {
        if *up != kinanim_core::SignedAxis::Y {
            eprintln!(
                "kinanim: warning: {}: the trial's up axis is {up}, but TRC files are read as Y up (OpenSim): \
                 analyse the TRC with --plane, or convert to .csv or .c3d, which keep the up axis",
                args.output.display()
            );
        }
    }
    kinanim_pipeline::inputs::check_outputs(
        std::slice::from_ref(&args.input),
        "arm5",
        &[(args.output.clone(), "the converted trial".to_string())],
    )?;
    kinanim_io::write_trial(&args.output, &trial)?;
    outln!("wrote {} ({} markers × {} frames)", args.output.display(), trial.markers.len(), trial.n_frames());
    Ok(())
}

/// Writes the session's trials and truth into `out`; returns the trial paths.
fn write_session(spec: &SessionSpec, out: &Path) -> Result<(Vec<kinanim_synth::Throw>, Vec<PathBuf>)> {
    create_folder(out)?;
    Ok(kinanim_pipeline::demo::write_session(spec, out)?)
}

fn synth(args: SynthArgs) -> Result<()> {
    if !(args.noise_mm.is_finite() && args.noise_mm >= 0.0) {
        anyhow::bail!(InputError::Usage {
            path: "--noise-mm".into(),
            message: format!("{} is not a non-negative number", args.noise_mm)
        });
    }
    let spec = SessionSpec { trials: args.trials, seed: args.seed, noise_mm: args.noise_mm, ..SessionSpec::default() };
    let (_, paths) = write_session(&spec, &args.out)?;
    outln!("wrote {} throws and truth.json to {}", paths.len(), args.out.display());
    Ok(())
}

fn demo(args: DemoArgs) -> Result<()> {
    let start = Instant::now();
    let bars: std::cell::RefCell<Option<indicatif::ProgressBar>> = Default::default();
    let progress = |what: &str, done: usize, total: usize| {
        let mut b = bars.borrow_mut();
        let bar = b.get_or_insert_with(|| crate::pictures::progress(total as u64, what));
        bar.set_position(done as u64);
        if done >= total {
            bar.finish_and_clear();
            *b = None;
        }
    };
    let options =
        kinanim_pipeline::demo::DemoOptions { out: args.out.clone(), seed: args.seed, sensitivity: args.sensitivity };
    let text = kinanim_pipeline::demo::run(&options, &progress).map_err(|e| match e {
        kinanim_pipeline::demo::DemoError::Input(e) => anyhow::Error::from(e),
        kinanim_pipeline::demo::DemoError::Gltf(e) => e.into(),
        kinanim_pipeline::demo::DemoError::Write(e) => e.into(),
        kinanim_pipeline::demo::DemoError::Picture(e) => anyhow::anyhow!(e),
        kinanim_pipeline::demo::DemoError::Io(m) => anyhow::anyhow!(m),
    })?;
    out!("{text}");
    outln!("done in {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}
