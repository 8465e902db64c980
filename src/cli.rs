//! Command-line definitions and the commands.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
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
use kinanim_pipeline::outputs::{self, ShardRun};
use kinanim_pipeline::shard::Shard;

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
    /// Track a video's markers and ball (MP4, MOV, AVI …, or a folder of PNG/JPEG frames) and
    /// calibrate them into metres: a trial ready for `analyze`.
    Track(TrackArgs),
    /// Open a video in the browser: serves the folder of VIDEO (or FOLDER) on 127.0.0.1 and
    /// prints its address; the page steps through the video's frames. Nothing is read outside
    /// that folder, nothing goes to the network. Ctrl-C stops it.
    Studio(StudioArgs),
    /// Calibrate cameras from a calibration object's known points: the DLT, the modified DLT
    /// and the lens's distortion; each camera's reprojection error, position and orientation.
    Calibrate(CalibrateArgs),
    /// Triangulate markers seen by two or more calibrated cameras (one pixel file per camera)
    /// into a 3-D trial in metres, in the calibration object's axes.
    Triangulate(TriangulateArgs),
    /// Joint angles in space from segment coordinate systems (three markers a segment), in the
    /// Euler/Cardan sequences a segments file names (ISB: Z-X-Y elbow and wrist, Y-X-Y shoulder).
    Angles(AnglesArgs),
}

#[derive(Args, Debug)]
pub struct AnglesArgs {
    /// A 3-D trial (CSV, TRC, C3D …).
    #[arg(value_name = "TRIAL")]
    pub input: PathBuf,
    /// The segments file (TOML: each segment's origin, axis and plane markers; each joint's
    /// proximal and distal segments and sequence).
    #[arg(long, value_name = "SEGMENTS.toml")]
    pub segments: PathBuf,
    /// Write the angles per frame (CSV, degrees) instead of printing their ranges.
    #[arg(long, value_name = "ANGLES.csv")]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// The calibration object: CSV `id,x_m,y_m,z_m`. Its points define the lab frame. Without
    /// it, a wand alone (--wand, --wand-length, --size, --focal-px) places the cameras.
    #[arg(long, value_name = "POINTS.csv", requires = "cameras")]
    pub points: Option<PathBuf>,
    /// One camera's pixels of the points: CSV `id,u_px,v_px` (v down); once per camera.
    #[arg(long = "camera", value_name = "CAM.csv", requires = "points")]
    pub cameras: Vec<PathBuf>,
    /// Without a calibration object: the cameras' focal length guessed in pixels (the lens's
    /// focal length over the sensor's pixel pitch: 12 mm / 5 µm = 2400), refined by the wand.
    /// One value for every camera, or one per camera in the --wand files' order (`2400,3200,3200`).
    #[arg(long, value_name = "PX[,PX…]", value_delimiter = ',', value_parser = |s: &str| real_in(s, 1.0, 1e6, "a focal length in pixels"))]
    pub focal_px: Vec<f64>,
    /// The lens model refined (after the modified DLT, or with a wand alone in the adjustment).
    #[arg(long, default_value = "radial", value_parser = ["none", "radial", "tangential"])]
    pub lens: String,
    /// The images' size, pixels (needed for --dltdv).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// The calibration to write (JSON).
    #[arg(long, value_name = "CAL.json")]
    pub out: PathBuf,
    /// Also write the cameras' 11 DLT coefficients as DLTdv and easyWand read them.
    #[arg(long, value_name = "COEFS.csv")]
    pub dltdv: Option<PathBuf>,
    /// A wand's views, one file per camera in the cameras' order (CSV
    /// `frame,a_u_px,a_v_px,b_u_px,b_v_px`): the cameras refined together by bundle adjustment.
    #[arg(long = "wand", value_name = "WAND.csv", requires = "wand_length")]
    pub wand: Vec<PathBuf>,
    /// The wand's length, metres (between its two markers' centres).
    #[arg(long, value_name = "M", requires = "wand", value_parser = |s: &str| real_in(s, 1e-3, 100.0, "a length in metres"))]
    pub wand_length: Option<f64>,
}

#[derive(Args, Debug)]
pub struct TriangulateArgs {
    /// The calibration: `kinanim calibrate`'s JSON, or DLTdv/easyWand 11-coefficient CSV (one
    /// column per camera; give --size).
    #[arg(long, value_name = "CAL.json|COEFS.csv")]
    pub calibration: PathBuf,
    /// The images' size, pixels, for a DLTdv/easyWand calibration (whose pixels count from the
    /// bottom); once for all cameras or once per camera.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Vec<(u32, u32)>,
    /// One pixel file per camera, in the calibration's order (`kinanim track --pixels` CSVs:
    /// `frame`, then `NAME_u,NAME_v` per marker).
    #[arg(value_name = "CAM.csv", required = true)]
    pub inputs: Vec<PathBuf>,
    /// Per camera, its frame offset (its frame f is the trial's frame f + N): `0,3,0`.
    #[arg(long, value_name = "N,N,…", value_delimiter = ',', allow_hyphen_values = true)]
    pub offset: Vec<i64>,
    /// A camera whose ray misses the point the others agree on by more than this many pixels is
    /// dropped for that sample (while three or more see it).
    #[arg(long, default_value_t = 10.0, value_name = "PX", value_parser = |s: &str| real_in(s, 1e-6, 1e6, "pixels"))]
    pub max_residual: f64,
    /// The rate, where the pixel files state none.
    #[arg(long, value_name = "HZ", value_parser = |s: &str| real_in(s, 1e-6, 1e7, "a rate in Hz"))]
    pub rate_hz: Option<f64>,
    /// The trial to write: .csv, .trc or .c3d (metres; beside it OUT.samples.csv holds each
    /// sample's residual, uncertainty and the cameras used).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct TrackArgs {
    /// The video, or a folder of PNG/JPEG frames (with --rate-hz).
    #[arg(value_name = "VIDEO|DIR")]
    pub input: PathBuf,
    /// The trial to write: .csv (metres, each marker's quality and source, each frame's time)
    /// or .trc; with --pixels a .csv of image coordinates.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The markers' model: `arm5` (hip → shoulder → elbow → wrist → finger) or a TOML model.
    #[arg(long, default_value = "arm5", value_name = "arm5|PATH")]
    pub model: String,
    /// The first identities as clicks: CSV `name,frame,u,v` (pixels, one frame), where the
    /// first frame alone does not tell the markers apart.
    #[arg(long, value_name = "FILE")]
    pub init: Option<PathBuf>,
    #[command(flatten)]
    pub calib: CalibrationArgs,
    /// Write image coordinates (NAME_u, NAME_v in pixels) instead of metres.
    #[arg(long)]
    pub pixels: bool,
    /// The frame rate: needed for a folder of frames; overrides the video's.
    #[arg(long, value_name = "HZ", value_parser = parse_rate, allow_hyphen_values = true)]
    pub rate_hz: Option<f64>,
    /// Track a video whose frame times stray more than half a frame from a fixed rate.
    #[arg(long)]
    pub allow_vfr: bool,
    /// Look for markers in the whole of every frame. By default every 8th frame is looked at
    /// whole and the others only as far from the latest sightings as --max-speed reaches, so
    /// something new far from every marker is found up to 7 frames late.
    #[arg(long)]
    pub look_everywhere: bool,
    /// The markers' colour: `white` or a saturated `#rrggbb`.
    #[arg(long, default_value = "white", value_name = "white|#rrggbb")]
    pub marker_color: kinanim_video::detect::MarkerColour,
    /// The ball's colour (`none`: no ball).
    #[arg(long, default_value = "#ff7f0e", value_name = "#rrggbb|none")]
    pub ball_color: String,
    /// The fastest a marker or the ball moves, m/s (with a calibration; else pixels per
    /// second are twice the frame's width).
    #[arg(long, default_value_t = 15.0, value_name = "M_PER_S", value_parser = |s: &str| real_in(s, 0.01, 1000.0, "a speed in m/s"))]
    pub max_speed: f64,
    /// The markers' smallest and largest radius, pixels.
    #[arg(long, default_value = "1.5,25", value_name = "MIN,MAX", value_parser = parse_xy)]
    pub marker_radius: [f64; 2],
    /// The sub-pixel step: the weighted centroid, or a Gaussian fitted after it (the less
    /// accurate on kinanim's test videos).
    #[arg(long, default_value = "centroid", value_name = "centroid|gaussian")]
    pub refine: kinanim_video::detect::Refinement,
}

#[derive(Args, Debug)]
pub struct StudioArgs {
    /// A video (opened first), a trial file or a folder: its folder is what the studio serves.
    #[arg(value_name = "VIDEO|FILE|DIR", default_value = ".")]
    pub path: PathBuf,
    /// The port (0: a free one, printed).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub port: u16,
    /// Listen on this address instead of 127.0.0.1: other machines can then reach the studio
    /// and every file in its folder.
    #[arg(long, value_name = "ADDRESS")]
    pub host: Option<std::net::IpAddr>,
    /// Keep projects (VIDEO.kinanim.json) and exports in this folder, at each video's place in
    /// the folder served, instead of beside the videos (for a read-only video folder).
    #[arg(long, value_name = "DIR")]
    pub project: Option<PathBuf>,
}

/// Pixels into lab metres in the plane of motion.
#[derive(Args, Debug)]
pub struct CalibrationArgs {
    /// Pixels per metre in the plane of motion (a camera square to it), with --origin.
    #[arg(long, value_name = "PX_PER_M", value_parser = |s: &str| real_in(s, 1e-6, 1e9, "a scale in px/m"), requires = "origin")]
    pub scale: Option<f64>,
    /// The pixel (u right, v down) of the lab origin.
    #[arg(long, value_name = "U,V", value_parser = parse_xy, allow_hyphen_values = true)]
    pub origin: Option<[f64; 2]>,
    /// The image direction of lab +x (toward the target), pixels; default 1,0 (to the right).
    #[arg(long, value_name = "DU,DV", value_parser = parse_xy, allow_hyphen_values = true)]
    pub x_axis: Option<[f64; 2]>,
    /// A planar calibration file (PLANE.json: a scale or a stick with an origin and a
    /// direction, or four or more known points for a homography).
    #[arg(long, value_name = "PLANE.json", conflicts_with_all = ["scale", "origin", "x_axis"])]
    pub calibration: Option<PathBuf>,
}

impl CalibrationArgs {
    /// The calibration the options give, if any.
    pub fn calibration(
        &self,
    ) -> Result<Option<(kinanim_video::plane::Calibration, kinanim_video::plane::CalibrationReport)>> {
        use kinanim_video::plane::{Calibration, PlaneFile};
        Ok(match (&self.calibration, self.scale, self.origin) {
            (Some(p), _, _) => Some(Calibration::load(p)?),
            (None, Some(s), Some(o)) => {
                let file = PlaneFile {
                    kinanim_plane: 1,
                    px_per_m: Some(s),
                    origin_px: Some(o),
                    x_axis_px: self.x_axis,
                    ..Default::default()
                };
                let usage = |message: String| InputError::Usage { path: "--scale".into(), message };
                Some(file.calibration().map_err(usage)?)
            }
            _ => None,
        })
    }
}

#[derive(Args, Debug, Clone)]
pub struct ReadArgs {
    /// Sample rate in Hz; wins over the file's time column or stated rate.
    #[arg(long, value_name = "HZ", value_parser = parse_rate, allow_hyphen_values = true)]
    pub rate_hz: Option<f64>,
    /// Length unit of the file's coordinates when it does not say (or says wrongly).
    #[arg(long, value_name = "mm|cm|m")]
    pub units: Option<LengthUnit>,
}

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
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
    pub shard: Option<Shard>,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// What to write: BVH, ASF+AMC, glTF binary, or the processed markers as C3D or TRC.
    #[arg(long, value_name = "bvh|asf|glb|c3d|trc")]
    pub format: kinanim_pipeline::export::ExportFormat,
    /// Output: a file (one input, or .glb holding every trial) or a folder (one file per trial).
    /// Default: the current folder, files named after the inputs (`kinanim.glb` for several).
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// How several trials share one .glb: `clips` (one character, one animation clip per
    /// trial), `overlay` (every trial's character on one spot, playing together) or
    /// `side-by-side` (each in its own lane, in a row along z).
    #[arg(long, default_value = "overlay", value_name = "clips|overlay|side-by-side")]
    pub layout: kinanim_export::gltf::Layout,
    /// Also put a small sphere on every marker of the model (.glb).
    #[arg(long)]
    pub markers: bool,
    /// Export only shard I of N of the inputs into the `--out` folder, with a manifest (not
    /// for .glb, one file of every trial); `kinanim merge` joins the shards' folders.
    #[arg(long, value_name = "I/N", requires = "out")]
    pub shard: Option<Shard>,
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

/// The inputs and the analysis options of every command that analyses trials.
#[derive(Args, Debug)]
pub struct AnalysisArgs {
    /// Trial files (.csv .txt .trc .c3d .kva) or folders of them, in trial order.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub inputs: Vec<PathBuf>,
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
    #[arg(long, default_value = "auto", value_name = "auto|H,V|fit", allow_hyphen_values = true)]
    pub plane: PlaneSpec,
    /// The body side to take the chain from when the file has both (labels with L/R, left/right
    /// prefixes or suffixes).
    #[arg(long, value_name = "left|right")]
    pub side: Option<kinanim_kinematics::Side>,
    #[command(flatten)]
    pub clean: CleanArgs,
    #[command(flatten)]
    pub release: ReleaseArgs,
}

impl AnalysisArgs {
    fn settings(&self) -> Result<AnalyzeSettings> {
        Ok(AnalyzeSettings {
            read: self.read.options(),
            model: if self.model.eq_ignore_ascii_case("auto") { Model::arm5() } else { Model::load(&self.model)? },
            auto_model: self.model.eq_ignore_ascii_case("auto"),
            kinematics: Options { plane: self.plane, flip_x: self.flip_x, side: self.side, flip_y: self.flip_y },
            cleaning: self.clean.cleaning(),
            release: self.release.settings(),
            model_markers_only: false,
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
    #[arg(long, default_value = "coordinate", value_name = "coordinate|marker")]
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
    #[arg(long, value_enum)]
    pub release_from: Option<ReleaseFrom>,
    /// Release estimator: `paper` (eqs. 4–5, corrected), `fit` (least-squares projectile through
    /// the ball) or `finger` (the finger's velocity). Default: fit with a tracked ball, else finger.
    #[arg(long, value_name = "paper|fit|finger")]
    pub release_method: Option<Method>,
    /// Frames after release the fit uses (frames R to R+K).
    #[arg(long, default_value_t = 10, value_name = "K", value_parser = ranged::<3, 1_000_000>, allow_hyphen_values = true)]
    pub fit_frames: usize,
    /// Gravity in the fit: fixed at 9.81 m/s² or free.
    #[arg(long, default_value = "fixed", value_name = "fixed|free")]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReleaseFrom {
    Finger,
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

/// `side`, `behind`, `above` or YAW,PITCH in degrees (the report's presets by name).
fn parse_view(s: &str) -> Result<kinanim_render::scene::ViewAngle, String> {
    let [yaw, pitch] = match s.trim().to_ascii_lowercase().as_str() {
        "side" => [0.0, 0.0],
        "behind" => [-35.0, 20.0],
        "above" => [0.0, 90.0],
        _ => parse_xy(s).map_err(|_| format!("{s:?}: expected side, behind, above or YAW,PITCH in degrees"))?,
    };
    kinanim_render::scene::ViewAngle::new(yaw.to_radians(), pitch.to_radians())
        .ok_or_else(|| format!("{s:?}: the pitch is within -90 to 90 degrees"))
}

/// Degrees, finite, at most ten turns either way.
fn parse_orbit(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(d) if d.is_finite() && d.abs() <= 3600.0 => Ok(d.to_radians()),
        _ => Err(format!("{s:?}: expected degrees to turn, -3600 to 3600 (360: once around)")),
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// `X.gif` (at most 50 frames/s: faster data keep every 2nd, 3rd … frame), `X.mp4` (needs
    /// ffmpeg; the data's rate), `X.png` (one still, see --frame) or a folder for PNG frames.
    #[arg(long, value_name = "X.gif|X.mp4|X.png|DIR")]
    pub out: PathBuf,
    /// The frame of a .png still, as the first trial's file numbers it. Default: its release
    /// frame, or its middle frame without one.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub frame: Option<i64>,
    /// `overlay` (all trials in one picture, aligned at release) or `side-by-side` (each in its
    /// own panel).
    #[arg(long, default_value = "overlay", value_name = "overlay|side-by-side")]
    pub layout: kinanim_render::raster::Layout,
    /// One colour per trial or per practice block.
    #[arg(long, default_value = "trial", value_name = "trial|block")]
    pub color_by: kinanim_render::ColorBy,
    /// Picture size, pixels.
    #[arg(long, default_value = "640x360", value_parser = parse_size, value_name = "WxH")]
    pub size: (u32, u32),
    /// Trials per practice block (for --color-by block).
    #[arg(long, default_value_t = 30, value_name = "N", value_parser = ranged::<1, 1_000_000>, allow_hyphen_values = true)]
    pub block: usize,
    /// The direction the scene is seen from, degrees: `side` (0,0), `behind` (-35,20), `above`
    /// (0,90), or YAW,PITCH — yaw about the vertical from the side view (positive turns toward
    /// the target's side, in front of the thrower), pitch above the horizontal (-90 to 90).
    /// The picture is orthographic, lab metres to pixels at one scale.
    #[arg(long, default_value = "side", value_parser = parse_view, value_name = "side|behind|above|YAW,PITCH", allow_hyphen_values = true)]
    pub view: kinanim_render::scene::ViewAngle,
    /// Turn the view about the vertical by DEG over the animation (360: once around), from
    /// --view; the picture is fitted to every direction it turns through.
    #[arg(long, default_value_t = 0.0, value_name = "DEG", value_parser = parse_orbit, allow_hyphen_values = true)]
    pub orbit: f64,
    /// Draw one tracked trial (a `kinanim track` CSV) over this video's own frames instead: its
    /// markers and names, the stick figure, low-quality samples in magenta, the ball; MP4 at
    /// the video's size and rate. A `--pixels` CSV is drawn as it is; metres become pixels
    /// through the calibration `track` used (--scale/--origin/--x-axis or --calibration).
    #[arg(long, value_name = "VIDEO")]
    pub video: Option<PathBuf>,
    #[command(flatten)]
    pub calib: CalibrationArgs,
    #[command(flatten)]
    pub analysis: AnalysisArgs,
}

#[derive(Args, Debug)]
pub struct ReportArgs {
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
    #[arg(long, default_value = "trial", value_name = "trial|block")]
    pub color_by: kinanim_render::ColorBy,
    /// Show a tracked trial's own video under its figure in the viewer (its frames resampled
    /// into the picture plane through the calibration `track` used: --scale/--origin/--x-axis
    /// or --calibration). Once per trial, in the trials' order.
    #[arg(long, value_name = "VIDEO")]
    pub video: Vec<PathBuf>,
    #[command(flatten)]
    pub calib: CalibrationArgs,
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
    #[arg(long, default_value_t = 3.0, value_name = "SD", value_parser = |s: &str| real_in(s, 0.0, 100.0, "a bound in SD"), allow_hyphen_values = true)]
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
    #[arg(long, value_name = "own|mean")]
    pub hold_x: Option<kinanim_coord::HoldX>,
    /// The execution variables: `speed,angle,height` (the paper's) or `speed,angle,height,x`
    /// (the release x a fourth variable that T shifts, N shrinks and C re-pairs like the
    /// others; the ICRV is the same as with each throw's own x).
    #[arg(long, default_value = "speed,angle,height", value_name = "speed,angle,height[,x]")]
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
    #[arg(long, default_value_t = 3.0, value_parser = |s: &str| real_in(s, 0.0, 1000.0, "a noise SD in mm"))]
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

/// A number from `lo` to `hi`.
fn real_in(s: &str, lo: f64, hi: f64, what: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("{s:?}: expected {what} from {lo} to {hi}")),
    }
}

impl ReadArgs {
    fn options(&self) -> ReadOptions {
        ReadOptions { rate_hz: self.rate_hz, units: self.units }
    }
}

/// Whether an error is the input's fault (exit code 2) rather than ours (exit code 1).
pub fn is_input_error(e: &anyhow::Error) -> bool {
    // Every reason the studio cannot start is the command line's: a folder, an address, a port.
    e.chain().any(|c| kinanim_pipeline::is_input_fault(c) || c.downcast_ref::<kinanim_studio::StudioError>().is_some())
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
        Command::Track(t) => track(t),
        Command::Studio(s) => studio(s),
        Command::Calibrate(c) => calibrate(c),
        Command::Triangulate(t) => triangulate(t),
        Command::Angles(a) => angles(a),
    }
}

fn calibrate(args: CalibrateArgs) -> Result<()> {
    let lens = match args.lens.as_str() {
        "none" => kinanim_camera::Lens::None,
        "tangential" => kinanim_camera::Lens::Tangential,
        _ => kinanim_camera::Lens::Radial,
    };
    if args.dltdv.is_some() && args.size.is_none() {
        anyhow::bail!(InputError::Usage {
            path: "--dltdv".into(),
            message: "DLTdv's pixels count from the image's bottom: give --size WxH".into()
        });
    }
    let wand = args
        .wand_length
        .filter(|_| !args.wand.is_empty())
        .map(|length_m| kinanim_pipeline::cameras::Wand { files: &args.wand, length_m });
    let c = match (&args.points, wand, args.focal_px.is_empty()) {
        (Some(points), wand, true) => {
            kinanim_pipeline::cameras::calibrate(points, &args.cameras, lens, args.size.unwrap_or((0, 0)), wand)?
        }
        (None, Some(wand), false) => {
            kinanim_pipeline::cameras::calibrate_from_wand(wand, lens, args.size.unwrap_or((0, 0)), &args.focal_px)?
        }
        (Some(points), _, false) => anyhow::bail!(InputError::Usage {
            path: points.clone(),
            message: "--focal-px is for a wand alone; a calibration object gives the focal lengths".into()
        }),
        (None, _, _) => anyhow::bail!(InputError::Usage {
            path: "--points".into(),
            message: "give a calibration object (--points and --camera per camera), or a wand alone (--wand per \
                      camera, --wand-length, --size and --focal-px)"
                .into()
        }),
    };
    let mut inputs = args.cameras.clone();
    inputs.extend(args.wand.iter().cloned());
    inputs.extend(args.points.iter().cloned());
    let mut planned = vec![(args.out.clone(), "the calibration".to_string())];
    if let Some(d) = &args.dltdv {
        planned.push((d.clone(), "the DLT coefficients".to_string()));
    }
    kinanim_pipeline::inputs::check_outputs(&inputs, "arm5", &planned)?;
    kinanim_io::write_atomic(&args.out, &c.file.to_json())?;
    if let Some(d) = &args.dltdv {
        kinanim_io::write_atomic(d, &c.file.to_dltdv_csv())?;
    }
    outln!("{}", c.text().trim_end());
    outln!("wrote {}", args.out.display());
    Ok(())
}

fn angles(args: AnglesArgs) -> Result<()> {
    let a = kinanim_pipeline::segments::angles(&args.input, &args.segments, &Default::default())?;
    match &args.out {
        Some(out) => {
            let planned = [(out.clone(), "the angles".to_string())];
            kinanim_pipeline::inputs::check_outputs(&[args.input.clone(), args.segments.clone()], "arm5", &planned)?;
            kinanim_io::write_atomic(out, &a.csv())?;
            outln!("{}wrote {}", a.text(), out.display());
        }
        None => outln!("{}", a.text().trim_end()),
    }
    Ok(())
}

fn triangulate(args: TriangulateArgs) -> Result<()> {
    let is_csv = args.calibration.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let cal = if is_csv {
        let sizes = match args.size.len() {
            0 => anyhow::bail!(InputError::Usage {
                path: args.calibration.clone(),
                message: "DLTdv coefficients count pixels from the image's bottom: give --size WxH".into()
            }),
            1 => vec![args.size[0]; args.inputs.len()],
            _ => args.size.clone(),
        };
        let text = String::from_utf8(kinanim_io::read_regular_file(&args.calibration)?)
            .map_err(|_| InputError::Usage { path: args.calibration.clone(), message: "not UTF-8 text".into() })?;
        let (cal, skews) = kinanim_camera::CalibrationFile::from_dltdv(&args.calibration, &text, &sizes)
            .map_err(|e| kinanim_pipeline::cameras::camera_error(e, &args.calibration))?;
        for (k, s) in skews.iter().enumerate().filter(|(_, s)| s.abs() > 0.5) {
            eprintln!("kinanim: warning: camera {}: its coefficients imply a skew of {s:.2} px, which a real camera lacks: dropped", k + 1);
        }
        cal
    } else {
        kinanim_camera::CalibrationFile::load(&args.calibration)
            .map_err(|e| kinanim_pipeline::cameras::camera_error(e, &args.calibration))?
    };
    let settings = kinanim_pipeline::cameras::TriangulateSettings {
        offsets: args.offset.clone(),
        max_residual_px: args.max_residual,
        rate_hz: args.rate_hz,
    };
    let t = kinanim_pipeline::cameras::triangulate(&cal, &args.inputs, &settings)?;
    let mut samples = args.out.clone().into_os_string();
    samples.push(".samples.csv");
    let samples = PathBuf::from(samples);
    let mut inputs = args.inputs.clone();
    inputs.push(args.calibration.clone());
    let planned =
        [(args.out.clone(), "the trial".to_string()), (samples.clone(), "the samples' residuals".to_string())];
    kinanim_pipeline::inputs::check_outputs(&inputs, "arm5", &planned)?;
    for w in &t.warnings {
        eprintln!("kinanim: warning: {}", crate::printable(w));
    }
    kinanim_io::write_trial(&args.out, &t.trial)?;
    kinanim_io::write_atomic(&samples, &t.samples_csv)?;
    outln!(
        "{} samples of {} markers triangulated over {} frames ({} with a camera dropped); wrote {} and {}",
        t.triangulated,
        t.trial.markers.len(),
        t.trial.frame_numbers.len(),
        t.with_dropped,
        args.out.display(),
        samples.display()
    );
    Ok(())
}

fn track(args: TrackArgs) -> Result<()> {
    use kinanim_video::detect::{DetectOptions, MarkerColour};
    let usage = |path: &str, message: String| InputError::Usage { path: path.into(), message };
    let model = Model::load(&args.model)?;
    let [r_min, r_max] = args.marker_radius;
    if !(r_min > 0.0 && r_max >= r_min) {
        anyhow::bail!(usage("--marker-radius", format!("{r_min},{r_max}: expected 0 < MIN ≤ MAX pixels")));
    }
    let calibration = args.calib.calibration()?;
    let ball = match args.ball_color.trim() {
        s if s.eq_ignore_ascii_case("none") => None,
        s => {
            let colour = s.parse::<MarkerColour>().map_err(|m| usage("--ball-color", m))?;
            Some(DetectOptions::ball(colour))
        }
    };
    let start = match &args.init {
        Some(p) => kinanim_video::track::Start::Clicks(kinanim_pipeline::track::read_init(p)?),
        None if model.name == "arm5" => {
            kinanim_video::track::Start::Geometry(kinanim_pipeline::track::ARM5_PROPORTIONS.to_vec())
        }
        None => anyhow::bail!(usage(
            "--init",
            format!("model {:?} gives no proportions to tell its markers apart: give --init", model.name)
        )),
    };
    let px_per_m = calibration.as_ref().map(|c| c.1.px_per_m);
    let video = kinanim_video::VideoOptions {
        source: kinanim_video::source::SourceOptions { rate_hz: args.rate_hz },
        markers: DetectOptions {
            colour: args.marker_color,
            min_radius_px: r_min,
            max_radius_px: r_max,
            refinement: args.refine,
            ..Default::default()
        },
        ball,
        names: model.chain.clone(),
        start,
        max_speed_px_per_s: px_per_m.map(|s| args.max_speed * s),
        allow_vfr: args.allow_vfr,
        look_everywhere: args.look_everywhere,
    };
    let to_trc = kinanim_io::Format::from_path(&args.out) == Some(kinanim_io::Format::Trc);
    if to_trc && args.pixels {
        anyhow::bail!(usage("--out", "image coordinates (--pixels) are written as .csv".into()));
    }
    let settings = kinanim_pipeline::track::TrackSettings { video, calibration, pixels: args.pixels };
    let planned = [(args.out.clone(), "the tracked trial".to_string())];
    // The video and a model file are inputs: neither is ever written over.
    kinanim_pipeline::inputs::check_outputs(std::slice::from_ref(&args.input), &args.model, &planned)?;
    let bar = crate::progress(0, "track");
    let run = kinanim_pipeline::track::track(&args.input, &settings, &|n, total| {
        if let Some(t) = total {
            bar.set_length(t as u64);
        }
        bar.set_position(n as u64);
    })?;
    bar.finish_and_clear();
    for w in &run.tracked.warnings {
        warn(&args.input, w);
    }
    match (&run.trial, to_trc) {
        (Some(trial), true) => kinanim_io::write_trial(&args.out, trial)?,
        _ => kinanim_io::write_atomic(&args.out, &run.csv())?,
    }
    out!("{}", run.text());
    outln!("wrote {}", args.out.display());
    Ok(())
}

/// One value as a JSON object, several as an array.
fn print_json<T: serde::Serialize>(items: &[T]) -> Result<()> {
    match items {
        [one] => crate::output::json(one),
        many => crate::output::json(many),
    }
    Ok(())
}

fn warn(path: &Path, what: &str) {
    eprintln!("kinanim: warning: {}: {}", path.display(), crate::printable(what));
}

/// A shard's run: its folder loses a previous run's manifest before anything is analysed.
fn shard_run(shard: Option<Shard>, out: Option<&Path>) -> Result<Option<ShardRun>> {
    let (Some(shard), Some(out)) = (shard, out) else { return Ok(None) };
    outputs::drop_stale_manifest(out)?;
    Ok(Some(ShardRun { shard, options: run_options() }))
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

fn analyze(args: AnalyzeArgs) -> Result<()> {
    let shard = shard_run(args.shard, args.out.as_deref())?;
    // What analyze writes is about the model's markers: it reads and cleans only those.
    let settings = AnalyzeSettings { model_markers_only: true, ..args.analysis.settings()? };
    // Everything is computed before anything is written: a bad file alone leaves no output; in a
    // batch the good files are written and the bad ones listed at the end.
    let batch = analyze_inputs(&args.analysis.inputs, &settings, args.shard)?;
    if let Some(out) = &args.out {
        outputs::write_analyses(&batch, out, &args.analysis.model, shard.as_ref())?;
    }
    if args.json {
        print_json(&batch.analyses.iter().map(|a| a.report()).collect::<Vec<_>>())?;
    } else {
        for a in &batch.analyses {
            out!("{}", kinanim_pipeline::text::summary(a));
        }
        if let Some(out) = &args.out {
            let n = batch.analyses.len();
            outln!("wrote {n} trial {} to {}", if n == 1 { "analysis" } else { "analyses" }, out.display());
        }
    }
    finish(&batch)
}

fn export(args: ExportArgs) -> Result<()> {
    let shard = shard_run(args.shard, args.out.as_deref())?;
    let settings = args.analysis.settings()?;
    let options = kinanim_pipeline::export::ExportOptions {
        format: args.format,
        layout: args.layout,
        markers: args.markers,
        out: args.out.clone(),
    };
    options.check_shard(args.shard.is_some())?;
    let batch = analyze_inputs(&args.analysis.inputs, &settings, args.shard)?;
    // Everything is built before anything is written.
    let exports = kinanim_pipeline::export::build_exports(&batch, &options)?;
    for w in &exports.warnings {
        eprintln!("kinanim: warning: {}", crate::printable(w));
    }
    let shard_out = shard.as_ref().zip(args.out.as_deref());
    outputs::write_exports(&batch, &exports, &args.analysis.model, shard_out, &mut |p| {
        outln!("wrote {}", p.display())
    })?;
    finish(&batch)
}

/// Analyses the inputs (or one shard of them) with one progress bar and prints the warnings;
/// when every file failed (in an unsharded run), lists them and stops.
fn analyze_inputs(inputs: &[PathBuf], settings: &AnalyzeSettings, shard: Option<Shard>) -> Result<Batch> {
    let files = kinanim_pipeline::inputs::expand_inputs(inputs)?;
    let selected = kinanim_pipeline::shard::selection(&files, shard);
    let bar = crate::progress(selected.len() as u64, "analyze");
    let batch = match shard {
        None => kinanim_pipeline::batch::analyze_batch(files, settings, &|| bar.inc(1))?,
        Some(_) => kinanim_pipeline::batch::analyze_part(files, &selected, settings, &|| bar.inc(1)),
    };
    bar.finish_and_clear();
    for a in &batch.analyses {
        for w in a.warnings() {
            warn(&a.path, &w);
        }
    }
    // A shard whose files all failed still writes its summary rows for the merge.
    if batch.analyses.is_empty() && shard.is_none() {
        finish(&batch)?;
        anyhow::bail!("no trial files to analyse");
    }
    Ok(batch)
}

fn merge(args: MergeArgs) -> Result<()> {
    let merged = kinanim_pipeline::shard::merge(&args.shards)?;
    outputs::write_merged(&merged, &args.shards, &args.out)?;
    let (n, command, files) = (merged.shards, &merged.command, merged.files.len());
    outln!("merged {n} shards of `{command}`: {files} files into {}", args.out.display());
    Ok(())
}

/// After a batch's outputs are written: lists the failures and makes the exit code non-zero.
fn finish(batch: &Batch) -> Result<()> {
    for (_, e) in &batch.failures {
        eprintln!("kinanim: error: {}", crate::printable(&e.to_string().replace('\n', " ")));
    }
    Ok(batch.outcome()?)
}

fn render(args: RenderArgs) -> Result<()> {
    use kinanim_pipeline::pictures::RenderTarget;
    if let Some(video) = &args.video {
        if !(args.view == kinanim_render::scene::ViewAngle::SIDE && args.orbit == 0.0) {
            anyhow::bail!(InputError::Usage {
                path: video.clone(),
                message: "--view and --orbit turn the lab's scene; over a video the camera's own view is drawn".into(),
            });
        }
        return render_on_video(video, &args);
    }
    let settings = args.analysis.settings()?;
    let mut target = RenderTarget::from_path(&args.out)?;
    let opts = kinanim_render::raster::RenderOptions {
        width_px: args.size.0,
        height_px: args.size.1,
        layout: args.layout,
        color_by: args.color_by,
        view: args.view,
        orbit_rad: args.orbit,
        ..Default::default()
    };
    target.check_size(&opts)?;
    let batch = analyze_inputs(&args.analysis.inputs, &settings, None)?;
    let session = kinanim_pipeline::view::session_view(&batch.analyses, args.block)?;
    target.choose_still(&batch.analyses[0], &session, args.frame)?;
    kinanim_pipeline::inputs::check_outputs(&batch.files, &args.analysis.model, &target.planned(&session, &opts)?)?;
    let bar = crate::progress(kinanim_render::raster::frame_count(&session, &opts) as u64, "render");
    let written =
        kinanim_pipeline::pictures::render_to(&session, &opts, &target, &|done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    match written.as_slice() {
        [one] => outln!("wrote {}", one.display()),
        many => outln!("wrote {} frames to {}", many.len(), args.out.display()),
    }
    finish(&batch)
}

/// `render --video`: one tracked trial over the video's frames.
fn render_on_video(video: &Path, args: &RenderArgs) -> Result<()> {
    let usage = |path: &Path, message: &str| InputError::Usage { path: path.to_path_buf(), message: message.into() };
    let [input] = args.analysis.inputs.as_slice() else {
        anyhow::bail!(usage(video, "--video draws one tracked trial: give one CSV"));
    };
    if !args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("mp4")) {
        anyhow::bail!(usage(&args.out, "--video writes an .mp4"));
    }
    let model = if args.analysis.model == "auto" { "arm5" } else { args.analysis.model.as_str() };
    let model = Model::load(model)?;
    let bytes = kinanim_io::read_regular_file(input)?;
    let pixels = if kinanim_pipeline::track::is_pixel_csv(&bytes) {
        kinanim_pipeline::track::read_pixel_csv(input, &bytes)?
    } else {
        let Some((calibration, _)) = args.calib.calibration()? else {
            anyhow::bail!(usage(
                input,
                "its metres need the calibration track used to be drawn on the video's pixels: give --scale PX_PER_M --origin U,V [--x-axis DU,DV] or --calibration PLANE.json"
            ));
        };
        let trial = kinanim_io::read_trial(input, &args.analysis.read.options())?;
        kinanim_pipeline::pictures::pixel_trial(&trial, &calibration)
    };
    let planned = [(args.out.clone(), "the video with the tracking drawn on it".to_string())];
    kinanim_pipeline::inputs::check_outputs(&[video.to_path_buf(), input.clone()], &args.analysis.model, &planned)?;
    let bar = crate::progress(0, "render");
    let written = kinanim_pipeline::pictures::render_on_video(video, &pixels, &model.chain, &args.out, &|n, total| {
        if let Some(t) = total {
            bar.set_length(t as u64);
        }
        bar.set_position(n as u64);
    })?;
    bar.finish_and_clear();
    outln!("wrote {}", written.display());
    Ok(())
}

fn studio(args: StudioArgs) -> Result<()> {
    let (root, open) = if args.path.is_dir() {
        (args.path.clone(), None)
    } else {
        let parent = args.path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        (parent.to_path_buf(), args.path.file_name().map(PathBuf::from))
    };
    if !args.path.exists() {
        anyhow::bail!(InputError::Usage { path: args.path.clone(), message: "no such file or folder".into() });
    }
    let options = kinanim_studio::StudioOptions {
        root,
        open,
        host: args.host.unwrap_or(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST)),
        port: args.port,
        allow_remote: args.host.is_some(),
        project_dir: args.project.clone(),
    };
    let studio = kinanim_studio::Studio::start(&options)?;
    kinanim_studio::announce(&studio, &mut std::io::stdout())?;
    studio.serve();
    Ok(())
}

fn report(args: ReportArgs) -> Result<()> {
    let settings = args.analysis.settings()?;
    let batch = analyze_inputs(&args.analysis.inputs, &settings, None)?;
    let mut session = kinanim_pipeline::view::session_view(&batch.analyses, args.block)?;
    let mut inputs = batch.files.clone();
    inputs.extend(args.video.iter().cloned());
    let planned = [(args.out.clone(), "the report".to_string())];
    kinanim_pipeline::inputs::check_outputs(&inputs, &args.analysis.model, &planned)?;
    if !args.video.is_empty() {
        let usage = |path: &Path, message: String| InputError::Usage { path: path.to_path_buf(), message };
        if args.video.len() != batch.files.len() {
            anyhow::bail!(usage(
                &args.video[0],
                format!(
                    "{} --video for {} trial files: give one video per trial, in the trials' order",
                    args.video.len(),
                    batch.files.len()
                )
            ));
        }
        let Some((calibration, _)) = args.calib.calibration()? else {
            anyhow::bail!(usage(
                &args.video[0],
                "the trials' metres need the calibration track used to place the video: give --scale PX_PER_M --origin U,V [--x-axis DU,DV] or --calibration PLANE.json".into()
            ));
        };
        for (analysis, view) in batch.analyses.iter().zip(&mut session.trials) {
            // Paired by file: a trial that failed to analyse takes its video with it.
            let Some(video) = batch.files.iter().position(|f| *f == analysis.path).map(|k| &args.video[k]) else {
                continue;
            };
            let bar = crate::progress(0, "video");
            let backdrop = kinanim_pipeline::pictures::video_backdrop(video, analysis, &calibration, &|n, total| {
                if let Some(t) = total {
                    bar.set_length(t as u64);
                }
                bar.set_position(n as u64);
            })?;
            bar.finish_and_clear();
            view.video = Some(backdrop);
        }
    } else if args.calib.calibration.is_some() || args.calib.scale.is_some() || args.calib.x_axis.is_some() {
        let option = if args.calib.calibration.is_some() { "--calibration" } else { "--scale" };
        anyhow::bail!(InputError::Usage {
            path: option.into(),
            message: "a calibration places a trial's video: give --video VIDEO too".into()
        });
    }
    let mut options = kinanim_render::report::ReportOptions { color_by: args.color_by, ..Default::default() };
    if let Some(title) = &args.title {
        options.title = title.clone();
    }
    let (section, warnings) =
        kinanim_pipeline::view::coordination_section(&batch.analyses, args.block, args.permutations);
    for w in warnings {
        eprintln!("kinanim: warning: {w}");
    }
    options.extra_sections.extend(section);
    kinanim_io::write_atomic(&args.out, kinanim_render::report::report_html(&session, &options).as_bytes())?;
    outln!("wrote {} ({} trials); open it in a browser", args.out.display(), session.trials.len());
    finish(&batch)
}

fn coord(args: CoordArgs) -> Result<()> {
    use kinanim_coord::Variables;
    let usage = |path: &str, message: String| InputError::Usage { path: path.into(), message };
    if args.block < 3 {
        anyhow::bail!(usage("--block", format!("{} trials per block; need at least 3", args.block)));
    }
    if args.variables == Variables::WithX && args.hold_x.is_some() {
        let why = "x is one of --variables, so it is permuted, not held: give one or the other";
        anyhow::bail!(usage("--hold-x", why.into()));
    }
    let settings = args.analysis.settings()?;
    let batch = analyze_inputs(&args.analysis.inputs, &settings, None)?;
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
    use kinanim_pipeline::session as s;
    let c = s::coordination(&batch.analyses, options)?;
    for w in s::coordination_warnings(&c.skipped, args.block) {
        eprintln!("kinanim: warning: {w}");
    }
    let mut json = s::coord_json(&c.rows, &c.blocks, &c.skipped, &c.options);
    if args.sensitivity {
        json.sensitivity = Some(s::estimator_sensitivity(&batch.analyses, &c.options));
    }
    if let Some(out) = &args.out {
        outputs::write_coordination(&batch, &args.analysis.model, out, &c, &json)?;
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&json)?);
        return finish(&batch);
    }
    out!("{}", s::coord_text(&c, &json));
    if let Some(out) = &args.out {
        let what = "session.csv, session.json, coord.json and the index plots (coord_*.svg, .png)";
        outln!("wrote {what} to {}", out.display());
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
        let why = "the table and --json would both go to standard output: give --out a file name";
        anyhow::bail!(InputError::Usage { path: "--out -".into(), message: why.into() });
    }
    let r = kinanim_pipeline::column::filter_column(&args.input, &options)?;
    for w in &r.warnings {
        warn(&args.input, w);
    }
    match &args.out {
        Some(_) if to_stdout => {
            out!("{}", r.csv());
            return Ok(());
        }
        Some(out) => {
            let planned = [(out.clone(), "the filtered table".to_string())];
            kinanim_pipeline::inputs::check_outputs(std::slice::from_ref(&args.input), "arm5", &planned)?;
            kinanim_io::write_atomic(out, r.csv().as_bytes())?;
        }
        None => {}
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&r.json)?);
        return Ok(());
    }
    out!("{}", r.text());
    if let (Some(a), Some(u)) = (r.json.acceleration_rms_error, r.json.unfiltered_acceleration_rms_error) {
        let against = args.compare_acceleration.as_deref().unwrap_or("");
        outln!("  second derivative against {against:?}: RMS error {a:.4} (unfiltered {u:.4})");
    }
    if let Some(out) = &args.out {
        outln!("wrote {}", out.display());
    }
    Ok(())
}

fn info(args: InfoArgs) -> Result<()> {
    let read = args.read.options();
    let extra = args.model.as_deref().map(Model::load).transpose()?;
    let infos: Vec<kinanim_pipeline::info::InfoJson> = args
        .inputs
        .iter()
        .map(|p| kinanim_pipeline::info::info_of(p, &read, extra.as_ref()))
        .collect::<Result<_, _>>()?;
    if args.json {
        return print_json(&infos);
    }
    for i in &infos {
        out!("{}", kinanim_pipeline::info::text(i));
    }
    Ok(())
}

fn convert(args: ConvertArgs) -> Result<()> {
    let trial = kinanim_pipeline::inputs::read_any(&args.input, &args.read.options())?;
    for w in &trial.warnings {
        warn(&args.input, w);
    }
    for w in kinanim_pipeline::inputs::conversion_warnings(&trial, &args.output) {
        warn(&args.output, &w);
    }
    let planned = [(args.output.clone(), "the converted trial".to_string())];
    kinanim_pipeline::inputs::check_outputs(std::slice::from_ref(&args.input), "arm5", &planned)?;
    kinanim_io::write_trial(&args.output, &trial)?;
    outln!("wrote {} ({} markers × {} frames)", args.output.display(), trial.markers.len(), trial.n_frames());
    Ok(())
}

fn synth(args: SynthArgs) -> Result<()> {
    let spec = SessionSpec { trials: args.trials, seed: args.seed, noise_mm: args.noise_mm, ..SessionSpec::default() };
    outputs::create_folder(&args.out)?;
    let (_, paths) = kinanim_pipeline::demo::write_session(&spec, &args.out)?;
    outln!("wrote {} throws and truth.json to {}", paths.len(), args.out.display());
    Ok(())
}

fn demo(args: DemoArgs) -> Result<()> {
    let start = Instant::now();
    let bars: std::cell::RefCell<Option<indicatif::ProgressBar>> = Default::default();
    let progress = |what: &str, done: usize, total: usize| {
        let mut b = bars.borrow_mut();
        let bar = b.get_or_insert_with(|| crate::progress(total as u64, what));
        bar.set_position(done as u64);
        if done >= total {
            bar.finish_and_clear();
            *b = None;
        }
    };
    let options =
        kinanim_pipeline::demo::DemoOptions { out: args.out.clone(), seed: args.seed, sensitivity: args.sensitivity };
    out!("{}", kinanim_pipeline::demo::run(&options, &progress)?);
    outln!("done in {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}
