//! What pictures need of trials, independent of how they were analysed.

use kinanim_skeleton::Character;

/// What picks a trial's colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorBy {
    /// Trial k gets `kinanim_skeleton::palette::trial_rgb(k)` (27 distinct colours).
    #[default]
    Trial,
    /// A trial of block b gets `kinanim_skeleton::palette::block_rgb(b)`.
    Block,
}

impl std::str::FromStr for ColorBy {
    type Err = String;
    /// `trial` or `block`.
    fn from_str(s: &str) -> Result<ColorBy, String> {
        match s.to_ascii_lowercase().as_str() {
            "trial" => Ok(ColorBy::Trial),
            "block" => Ok(ColorBy::Block),
            _ => Err(format!("{s:?}: expected trial or block")),
        }
    }
}

/// Trial `i`'s colour under `by`: the one rule every picture of a session follows (the GIF,
/// the frames, the plots and the report).
pub fn trial_colour(session: &SessionView, by: ColorBy, i: usize) -> [u8; 3] {
    match by {
        ColorBy::Trial => kinanim_skeleton::palette::trial_rgb(i),
        ColorBy::Block => kinanim_skeleton::palette::block_rgb(session.trials.get(i).map_or(1, |t| t.block.max(1))),
    }
}

/// The release of one throw, for tables and plots. Degrees here: this is an edge.
#[derive(Clone, Debug, PartialEq)]
pub struct ReleaseView {
    /// The release frame index (0-based) in the trial.
    pub index: usize,
    /// The release frame as the file numbers it.
    pub frame: i64,
    pub speed_m_per_s: f64,
    pub angle_deg: f64,
    pub height_m: f64,
    pub x_m: f64,
    /// Signed miss at the target (NaN when the flight never reaches it).
    pub miss_m: f64,
    pub flight_time_s: f64,
}

/// One trial, ready to draw.
#[derive(Clone, Debug)]
pub struct TrialView {
    /// Skeleton, motion, the ball's path and the model's markers (lab metres, XY plane).
    /// Joint positions per frame: `character.skeleton.world_positions(&character.motion, i)`.
    pub character: Character,
    /// Practice block, 1-based (trials 1–30 are block 1 by default).
    pub block: usize,
    pub sample_rate_hz: f64,
    /// The joints that have angles (the chain's inner markers), and θ per joint per frame,
    /// degrees, NaN where missing.
    pub joint_names: Vec<String>,
    pub theta_deg: Vec<Vec<f64>>,
    /// The paper's α and the clinical angle (zero at the joint's neutral posture, positive in
    /// flexion) per joint per frame, degrees, NaN where missing.
    pub alpha_deg: Vec<Vec<f64>>,
    pub flexion_deg: Vec<Vec<f64>>,
    /// Segment names and the measured length per segment per frame, metres (NaN missing).
    pub segment_names: Vec<String>,
    pub segment_lengths_m: Vec<Vec<f64>>,
    pub release: Option<ReleaseView>,
    /// The trial's own video frames, to show under its figure (the report's viewer).
    pub video: Option<VideoBackdrop>,
}

/// A trial's video frames laid in its picture plane: each frame resampled so that the image
/// (`width_px × height_px`, rows from the top) covers the rectangle `min_m`–`max_m` of the
/// plane (its right and up, metres, as the figure's points; z = 0), its top left corner at
/// `(min_m[0], max_m[1])`. JPEG, one per trial frame, `None` where the video has no such frame.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoBackdrop {
    /// The video's file name, as the report names it.
    pub source: String,
    pub width_px: u32,
    pub height_px: u32,
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
    pub frames_jpeg: Vec<Option<Vec<u8>>>,
}

impl TrialView {
    pub fn n_frames(&self) -> usize {
        self.character.motion.n_frames()
    }

    /// Time of frame `i` relative to release (or to the first frame without one), seconds.
    pub fn time_rel_release_s(&self, i: usize) -> f64 {
        let r = self.release.as_ref().map_or(0, |r| r.index);
        (i as f64 - r as f64) / self.sample_rate_hz
    }

    /// Joint world positions at frame `i` in the picture plane (x, y), metres.
    pub fn joints_at(&self, i: usize) -> Vec<[f64; 2]> {
        self.character.skeleton.world_positions(&self.character.motion, i).iter().map(|p| [p[0], p[1]]).collect()
    }
}

/// A set of trials and the target they were thrown at.
#[derive(Clone, Debug)]
pub struct SessionView {
    pub trials: Vec<TrialView>,
    /// The target, when the trials were thrown at one.
    pub target: Option<kinanim_ball::Target>,
    /// What the picture's axes are in the lab, in words (`right = +x, up = +y, seen from +z`).
    pub plane: String,
}

impl SessionView {
    /// The number of blocks (the largest block number).
    pub fn n_blocks(&self) -> usize {
        self.trials.iter().map(|t| t.block).max().unwrap_or(0)
    }
}
