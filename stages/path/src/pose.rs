//! Object pose (thesis 3.4.1, eq. 3.36–3.38): the measured pose of the
//! marker rigid body `r` in the motion-capture frame `m`, and the chain
//! `T_0^j = T_0^m · T_m^r · T_r^j` that puts the object frame `j` into the
//! robot base frame `0`.
//!
//! Design:
//! - A pose is stored as plain data ([`Pose`]: position + unit quaternion
//!   `w, x, y, z`) and converted to a nalgebra `Isometry3` for arithmetic.
//! - Quaternion inputs name their component order ([`QuaternionOrder`]).
//!   A quaternion whose length is within 1e-5 of 1 is normalised silently
//!   (that is the rounding of a 6-digit export); within 1e-3 it is
//!   normalised with a warning; further off is an error naming the source.
//! - Motive (OptiTrack) CSV ([`parse_motive_csv`]): the export layout of
//!   format 1.2x, read by the header rows' labels, not by fixed column
//!   positions, so extra columns (TimeCode, markers, other rigid bodies, a
//!   `Parent` row) do not matter. Frames of the chosen rigid body inside the
//!   window are used unless a cell is empty (the body was not tracked) or
//!   the mean marker error is above the limit. The position is the mean;
//!   the orientation is the average quaternion by the eigenvector method
//!   (Markley et al. 2007: the eigenvector of `Σ q qᵀ` with the largest
//!   eigenvalue), which needs no sign alignment and is exact for identical
//!   frames. The spread (position standard deviation and largest deviation,
//!   RMS and largest angle to the mean) is reported.

use nalgebra::{Isometry3, Matrix4, Quaternion, Translation3, UnitQuaternion, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Errors of pose input. Each names the source and what to do.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// A quaternion is too far from unit length to be a rotation.
    #[error(
        "{source_name}: quaternion {value:?} has length {norm:.6}, more than 0.001 from 1; \
         check the component order ({order}) and that all four components are given"
    )]
    NotUnit {
        /// Where the quaternion came from.
        source_name: String,
        /// The components as given.
        value: [f64; 4],
        /// Their length.
        norm: f64,
        /// The order they were read in.
        order: &'static str,
    },
    /// A number is NaN or infinite.
    #[error("{source_name}: {what} is not finite ({value:?})")]
    NonFinite {
        /// Where it came from.
        source_name: String,
        /// Which value.
        what: &'static str,
        /// The components.
        value: Vec<f64>,
    },
    /// The Motive CSV has no content.
    #[error("Motive CSV is empty; export the take from Motive (File → Export Tracking Data → CSV)")]
    EmptyMotiveCsv,
    /// The file is not a Motive CSV or its header is incomplete.
    #[error("Motive CSV, line {line}: {what}")]
    MotiveHeader {
        /// Line (1-based).
        line: u64,
        /// What is wrong and what to do.
        what: String,
    },
    /// A cell holds something that is not a number.
    #[error("Motive CSV, line {line}, column {column}: {what} {value:?} is not a number")]
    MotiveCell {
        /// Line (1-based).
        line: u64,
        /// Column (1-based).
        column: usize,
        /// What the column holds.
        what: &'static str,
        /// The cell.
        value: String,
    },
    /// The requested rigid body is not in the file.
    #[error(
        "Motive CSV: no rigid body named {name:?}; the file has: {}",
        list(present)
    )]
    RigidBodyAbsent {
        /// The requested name.
        name: String,
        /// Rigid bodies in the file, in column order.
        present: Vec<String>,
    },
    /// The header is complete but no frame follows it.
    #[error(
        "Motive CSV: the file has no frames (its {lines} lines are all header); export the take \
         with its tracking data (File → Export Tracking Data → CSV)"
    )]
    NoFrames {
        /// Lines in the file.
        lines: u64,
    },
    /// No frame of the window could be used.
    #[error(
        "Motive CSV: rigid body {name:?} has no usable frame in the window ({in_window} frames in \
         the window: {missing} with missing data, {marker_error} with mean marker error above \
         {max_marker_error_mm} mm); widen pose.motive.window_s or raise pose.motive.max_marker_error_mm"
    )]
    NoValidFrames {
        /// Rigid body.
        name: String,
        /// Frames inside the window.
        in_window: u32,
        /// Dropped for empty cells.
        missing: u32,
        /// Dropped for marker error.
        marker_error: u32,
        /// The limit, mm.
        max_marker_error_mm: f64,
    },
    /// A JSON pose file could not be read.
    #[error("pose JSON, line {line}, column {column}: {message}")]
    Json {
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// serde_json's message.
        message: String,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "no rigid bodies at all".into()
    } else {
        names.join(", ")
    }
}

/// Order of quaternion components in an input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum QuaternionOrder {
    /// Scalar first (this crate, the thesis' `{η ε}`).
    Wxyz,
    /// Scalar last (Motive, ROS, Eigen's coefficient order).
    Xyzw,
}

impl QuaternionOrder {
    fn name(self) -> &'static str {
        match self {
            QuaternionOrder::Wxyz => "wxyz",
            QuaternionOrder::Xyzw => "xyzw",
        }
    }

    /// Reorders to `(w, x, y, z)`.
    pub fn to_wxyz(self, q: [f64; 4]) -> [f64; 4] {
        match self {
            QuaternionOrder::Wxyz => q,
            QuaternionOrder::Xyzw => [q[3], q[0], q[1], q[2]],
        }
    }
}

/// Below this deviation of `|q|` from 1 a quaternion is normalised silently.
pub const QUAT_SILENT: f64 = 1e-5;
/// Up to this deviation it is normalised with a warning; beyond, an error.
pub const QUAT_LIMIT: f64 = 1e-3;

/// A rigid transform `T_a_b` as plain data: where frame `b` is in frame `a`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Pose {
    /// Origin of `b` in `a`, m.
    pub position: [f64; 3],
    /// Rotation `R_a_b` as a unit quaternion `(w, x, y, z)`.
    pub orientation: [f64; 4],
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose {
        position: [0.0; 3],
        orientation: [1.0, 0.0, 0.0, 0.0],
    };

    /// From a position (m) and a quaternion in the named order. Returns the
    /// pose and a warning when the quaternion had to be normalised
    /// noticeably. `source` names the input in messages (e.g.
    /// `"pose.t_m_r"`).
    pub fn from_position_quaternion(
        position: [f64; 3],
        quaternion: [f64; 4],
        order: QuaternionOrder,
        source: &str,
    ) -> Result<(Pose, Option<String>), PoseError> {
        if position.iter().any(|v| !v.is_finite()) {
            return Err(PoseError::NonFinite {
                source_name: source.into(),
                what: "position",
                value: position.to_vec(),
            });
        }
        let (q, warning) = unit_quaternion(quaternion, order, source)?;
        Ok((
            Pose {
                position,
                orientation: q,
            },
            warning,
        ))
    }

    /// As a nalgebra isometry.
    pub fn isometry(&self) -> Isometry3<f64> {
        let [w, x, y, z] = self.orientation;
        Isometry3::from_parts(
            Translation3::new(self.position[0], self.position[1], self.position[2]),
            UnitQuaternion::new_normalize(Quaternion::new(w, x, y, z)),
        )
    }

    /// From a nalgebra isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Pose {
        let t = iso.translation.vector;
        let q = iso.rotation.quaternion();
        Pose {
            position: [t.x, t.y, t.z],
            orientation: [q.w, q.i, q.j, q.k],
        }
    }
}

/// Checks and normalises a quaternion given in `order`; see the module
/// documentation for the thresholds.
pub fn unit_quaternion(
    q: [f64; 4],
    order: QuaternionOrder,
    source: &str,
) -> Result<([f64; 4], Option<String>), PoseError> {
    if q.iter().any(|v| !v.is_finite()) {
        return Err(PoseError::NonFinite {
            source_name: source.into(),
            what: "quaternion",
            value: q.to_vec(),
        });
    }
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let off = (n - 1.0).abs();
    if off > QUAT_LIMIT {
        return Err(PoseError::NotUnit {
            source_name: source.into(),
            value: q,
            norm: n,
            order: order.name(),
        });
    }
    let warning = (off > QUAT_SILENT)
        .then(|| format!("{source}: quaternion {q:?} had length {n:.6}; normalised"));
    let q = order.to_wxyz(q).map(|v| v / n);
    Ok((q, warning))
}

/// A measured `T_m^r` with what the measurement says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MeasuredPose {
    /// Pose of the rigid body `r` in the motion-capture frame `m`.
    pub t_m_r: Pose,
    /// Spread over the averaged frames (Motive input only).
    pub spread: Option<PoseSpread>,
    /// Frames averaged (1 for a single pose).
    pub frames_used: u32,
    /// Frames in the window dropped for empty cells.
    pub frames_missing: u32,
    /// Frames in the window dropped for mean marker error above the limit.
    pub frames_marker_error: u32,
    /// Things the user should know (normalised quaternions, dropped frames,
    /// unusual export settings).
    pub warnings: Vec<String>,
}

/// Spread of the averaged frames around the mean.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PoseSpread {
    /// Standard deviation of each position coordinate, mm.
    pub position_std_mm: [f64; 3],
    /// Largest distance of a frame's position from the mean, mm.
    pub position_max_mm: f64,
    /// RMS rotation angle between a frame and the mean, degrees.
    pub angle_rms_deg: f64,
    /// Largest rotation angle between a frame and the mean, degrees.
    pub angle_max_deg: f64,
}

/// Which frames of a take to average.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", tag = "by")]
pub enum FrameWindow {
    /// Every frame.
    #[default]
    All,
    /// Frame numbers `first..=last` (the `Frame` column).
    Frames {
        /// First frame number.
        first: u64,
        /// Last frame number.
        last: u64,
    },
    /// Times `start..=end`, s (the `Time (Seconds)` column).
    Seconds {
        /// Start time, s.
        start: f64,
        /// End time, s.
        end: f64,
    },
}

impl FrameWindow {
    fn contains(&self, frame: u64, time: f64) -> bool {
        match *self {
            FrameWindow::All => true,
            FrameWindow::Frames { first, last } => (first..=last).contains(&frame),
            FrameWindow::Seconds { start, end } => time >= start && time <= end,
        }
    }
}

/// Options for reading a Motive CSV.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct MotiveOptions {
    /// Name of the rigid body on the object (the `Name` row).
    pub rigid_body: String,
    /// Frames to average.
    pub window: FrameWindow,
    /// Frames whose mean marker error is above this are dropped, m.
    pub max_marker_error: f64,
}

/// The header of a Motive CSV: the labelled rows and where the data starts.
struct MotiveHeader {
    units: f64,
    types: Vec<String>,
    names: Vec<String>,
    groups: Vec<String>,
    axes: Vec<String>,
    warnings: Vec<String>,
}

/// Columns of one rigid body.
struct BodyColumns {
    /// Rotation X, Y, Z, W.
    rotation: [usize; 4],
    /// Position X, Y, Z.
    position: [usize; 3],
    /// Mean marker error, if exported.
    error: Option<usize>,
}

/// One accepted frame.
struct FrameSample {
    position: [f64; 3],
    quaternion: [f64; 4],
}

/// Reads `T_m^r` of one rigid body from a Motive CSV export (see the module
/// documentation for the layout and the averaging).
pub fn parse_motive_csv(bytes: &[u8], opts: &MotiveOptions) -> Result<MeasuredPose, PoseError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(PoseError::EmptyMotiveCsv);
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut rows: Vec<(u64, csv::StringRecord)> = Vec::new();
    for rec in reader.records() {
        let rec = rec.map_err(|e| PoseError::MotiveHeader {
            line: e.position().map_or(0, |p| p.line()),
            what: format!("cannot be read as CSV ({e})"),
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        rows.push((line, rec));
    }
    let (header, data_from) = read_header(&rows)?;
    let cols = body_columns(&header, &opts.rigid_body, rows[data_from - 1].0)?;
    if rows.len() <= data_from {
        // Not a window problem: widening `window_s` would not help.
        return Err(PoseError::NoFrames {
            lines: rows[rows.len() - 1].0,
        });
    }
    let mut warnings = header.warnings.clone();
    let mut frames = Vec::new();
    let (mut in_window, mut missing, mut marker_error, mut normalised) = (0u32, 0u32, 0u32, 0u32);
    let mut worst_norm_off: f64 = 0.0;
    for (line, rec) in &rows[data_from..] {
        let frame = cell_number(rec, 0, *line, "frame number")?.unwrap_or(f64::NAN);
        let time = cell_number(rec, 1, *line, "time")?.unwrap_or(f64::NAN);
        if !frame.is_finite() || !opts.window.contains(frame as u64, time) {
            continue;
        }
        in_window += 1;
        let sample = match read_frame(rec, *line, &cols, &header, opts)? {
            Frame::Used(s) => s,
            Frame::Missing => {
                missing += 1;
                continue;
            }
            Frame::MarkerError => {
                marker_error += 1;
                continue;
            }
        };
        let n = sample.quaternion.iter().map(|v| v * v).sum::<f64>().sqrt();
        let source = format!("Motive CSV, line {line}, frame {frame}");
        let (q, warn) = unit_quaternion(sample.quaternion, QuaternionOrder::Xyzw, &source)?;
        if warn.is_some() {
            normalised += 1;
            worst_norm_off = worst_norm_off.max((n - 1.0).abs());
        }
        frames.push(FrameSample {
            position: sample.position,
            quaternion: q,
        });
    }
    if frames.is_empty() {
        return Err(PoseError::NoValidFrames {
            name: opts.rigid_body.clone(),
            in_window,
            missing,
            marker_error,
            max_marker_error_mm: opts.max_marker_error * 1e3,
        });
    }
    if missing > 0 || marker_error > 0 {
        warnings.push(format!(
            "rigid body {:?}: {} of {in_window} frames dropped ({missing} with missing data, \
             {marker_error} with mean marker error above {} mm)",
            opts.rigid_body,
            missing + marker_error,
            opts.max_marker_error * 1e3
        ));
    }
    if normalised > 0 {
        warnings.push(format!(
            "{normalised} frames had quaternions up to {worst_norm_off:.1e} off unit length; normalised"
        ));
    }
    let (t_m_r, spread) = average(&frames);
    Ok(MeasuredPose {
        t_m_r,
        spread: Some(spread),
        frames_used: frames.len() as u32,
        frames_missing: missing,
        frames_marker_error: marker_error,
        warnings,
    })
}

/// What became of one frame.
enum Frame {
    Used(FrameSample),
    /// A rotation or position cell is empty: the body was not tracked.
    Missing,
    /// Mean marker error above the limit.
    MarkerError,
}

/// One frame of the rigid body.
fn read_frame(
    rec: &csv::StringRecord,
    line: u64,
    cols: &BodyColumns,
    header: &MotiveHeader,
    opts: &MotiveOptions,
) -> Result<Frame, PoseError> {
    let mut rot = [0.0; 4];
    for (k, &c) in cols.rotation.iter().enumerate() {
        match cell_number(rec, c, line, "rotation")? {
            Some(v) => rot[k] = v,
            None => return Ok(Frame::Missing),
        }
    }
    let mut pos = [0.0; 3];
    for (k, &c) in cols.position.iter().enumerate() {
        match cell_number(rec, c, line, "position")? {
            Some(v) => pos[k] = v * header.units,
            None => return Ok(Frame::Missing),
        }
    }
    if let Some(c) = cols.error
        && let Some(e) = cell_number(rec, c, line, "mean marker error")?
        && e * header.units > opts.max_marker_error
    {
        return Ok(Frame::MarkerError);
    }
    Ok(Frame::Used(FrameSample {
        position: pos,
        quaternion: rot,
    }))
}

/// The number in cell `c`, `None` when the cell is empty or absent.
fn cell_number(
    rec: &csv::StringRecord,
    c: usize,
    line: u64,
    what: &'static str,
) -> Result<Option<f64>, PoseError> {
    match rec.get(c) {
        None | Some("") => Ok(None),
        Some(s) => s
            .parse::<f64>()
            .map(Some)
            .map_err(|_| PoseError::MotiveCell {
                line,
                column: c + 1,
                what,
                value: s.into(),
            }),
    }
}

/// Reads the metadata line and the labelled header rows. Returns the header
/// and the index of the first data row.
fn read_header(rows: &[(u64, csv::StringRecord)]) -> Result<(MotiveHeader, usize), PoseError> {
    let (line0, meta) = &rows[0];
    if meta.get(0) != Some("Format Version") {
        return Err(PoseError::MotiveHeader {
            line: *line0,
            what: "the first line should start with \"Format Version\"; this is not a Motive CSV export".into(),
        });
    }
    let value = |key: &str| {
        let cells: Vec<&str> = meta.iter().collect();
        cells
            .iter()
            .position(|c| *c == key)
            .and_then(|i| cells.get(i + 1).map(|v| v.to_string()))
    };
    let mut warnings = Vec::new();
    if let Some(rt) = value("Rotation Type")
        && rt != "Quaternion"
    {
        return Err(PoseError::MotiveHeader {
            line: *line0,
            what: format!(
                "Rotation Type is {rt:?}; export again with Rotation Type \"Quaternion\""
            ),
        });
    }
    let units = match value("Length Units").as_deref() {
        Some("Meters") => 1.0,
        Some("Centimeters") => 1e-2,
        Some("Millimeters") => 1e-3,
        Some(other) => {
            return Err(PoseError::MotiveHeader {
                line: *line0,
                what: format!("Length Units {other:?} is not Meters, Centimeters or Millimeters"),
            });
        }
        None => {
            warnings.push(
                "Motive CSV has no \"Length Units\"; assuming Meters (Motive's default)".into(),
            );
            1.0
        }
    };
    if let Some(space) = value("Coordinate Space")
        && space != "Global"
    {
        warnings.push(format!(
            "Motive CSV Coordinate Space is {space:?}; the pose chain (3.38) expects Global coordinates"
        ));
    }
    let frame_row = rows
        .iter()
        .position(|(_, r)| r.get(0) == Some("Frame"))
        .ok_or_else(|| PoseError::MotiveHeader {
            line: rows.last().map_or(0, |r| r.0),
            what:
                "no column header row starting with \"Frame\" (Frame, Time (Seconds), X, Y, Z, W…)"
                    .into(),
        })?;
    let labelled = |label: &str| {
        rows[1..frame_row]
            .iter()
            .find(|(_, r)| r.iter().take(3).any(|c| c == label))
            .map(|(_, r)| r.iter().map(str::to_string).collect::<Vec<_>>())
    };
    let missing_row = |label: &str| PoseError::MotiveHeader {
        line: rows[frame_row].0,
        what: format!(
            "no \"{label}\" header row above the column names; export with Header Information on"
        ),
    };
    let types = labelled("Type").ok_or_else(|| missing_row("Type"))?;
    let names = labelled("Name").ok_or_else(|| missing_row("Name"))?;
    if frame_row < 2 {
        return Err(missing_row("Rotation/Position"));
    }
    let groups: Vec<String> = rows[frame_row - 1].1.iter().map(str::to_string).collect();
    let axes: Vec<String> = rows[frame_row].1.iter().map(str::to_string).collect();
    Ok((
        MotiveHeader {
            units,
            types,
            names,
            groups,
            axes,
            warnings,
        },
        frame_row + 1,
    ))
}

/// The columns of rigid body `name`.
fn body_columns(h: &MotiveHeader, name: &str, line: u64) -> Result<BodyColumns, PoseError> {
    fn get(v: &[String], c: usize) -> &str {
        v.get(c).map_or("", String::as_str)
    }
    let mut rotation = [None; 4];
    let mut position = [None; 3];
    let mut error = None;
    let mut present: Vec<String> = Vec::new();
    for c in 0..h.types.len() {
        if get(&h.types, c) != "Rigid Body" {
            continue;
        }
        let n = get(&h.names, c);
        if !present.iter().any(|p| p == n) {
            present.push(n.to_string());
        }
        if n != name {
            continue;
        }
        let axis = ["X", "Y", "Z", "W"]
            .iter()
            .position(|a| *a == get(&h.axes, c));
        match (get(&h.groups, c), axis) {
            ("Rotation", Some(a)) => rotation[a] = Some(c),
            ("Position", Some(a)) if a < 3 => position[a] = Some(c),
            ("Mean Marker Error", _) => error = Some(c),
            _ if get(&h.axes, c) == "Mean Marker Error" => error = Some(c),
            _ => {}
        }
    }
    if !present.iter().any(|p| p == name) {
        return Err(PoseError::RigidBodyAbsent {
            name: name.into(),
            present,
        });
    }
    let incomplete = |what: &str| PoseError::MotiveHeader {
        line,
        what: format!(
            "rigid body {name:?} has no {what} column; export with Rotation Type Quaternion and positions"
        ),
    };
    let rotation = [
        rotation[0].ok_or_else(|| incomplete("rotation X"))?,
        rotation[1].ok_or_else(|| incomplete("rotation Y"))?,
        rotation[2].ok_or_else(|| incomplete("rotation Z"))?,
        rotation[3].ok_or_else(|| incomplete("rotation W"))?,
    ];
    let position = [
        position[0].ok_or_else(|| incomplete("position X"))?,
        position[1].ok_or_else(|| incomplete("position Y"))?,
        position[2].ok_or_else(|| incomplete("position Z"))?,
    ];
    Ok(BodyColumns {
        rotation,
        position,
        error,
    })
}

/// Mean position and eigenvector-average quaternion, with the spread.
fn average(frames: &[FrameSample]) -> (Pose, PoseSpread) {
    let n = frames.len() as f64;
    let mut mean = [0.0; 3];
    let mut m = Matrix4::<f64>::zeros();
    for f in frames {
        for (m, p) in mean.iter_mut().zip(f.position) {
            *m += p / n;
        }
        let q = nalgebra::Vector4::from(f.quaternion);
        m += q * q.transpose();
    }
    let eig = m.symmetric_eigen();
    let best = eig.eigenvalues.imax();
    let v = eig.eigenvectors.column(best);
    let mut q = [v[0], v[1], v[2], v[3]];
    // The eigenvector's sign is arbitrary: take the one of the first frame.
    let f0 = frames[0].quaternion;
    if q.iter().zip(f0).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
        q = q.map(|x| -x);
    }
    let qn = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let q = q.map(|x| x / qn);
    let mut var = [0.0; 3];
    let (mut pmax, mut a2, mut amax): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for f in frames {
        let d: [f64; 3] = std::array::from_fn(|k| f.position[k] - mean[k]);
        for k in 0..3 {
            var[k] += d[k] * d[k] / n;
        }
        pmax = pmax.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
        let c = q
            .iter()
            .zip(f.quaternion)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            .abs()
            .min(1.0);
        let angle = 2.0 * c.acos();
        a2 += angle * angle / n;
        amax = amax.max(angle);
    }
    let spread = PoseSpread {
        position_std_mm: var.map(|v| v.sqrt() * 1e3),
        position_max_mm: pmax * 1e3,
        angle_rms_deg: a2.sqrt().to_degrees(),
        angle_max_deg: amax.to_degrees(),
    };
    (
        Pose {
            position: mean,
            orientation: q,
        },
        spread,
    )
}

/// A pose file in JSON:
/// `{"position_mm": [x, y, z], "quaternion": [..], "quaternion_order": "wxyz"}`
/// (or `position_m`). Unknown keys are errors, so a typo is not ignored.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseJson {
    position_mm: Option<[f64; 3]>,
    position_m: Option<[f64; 3]>,
    quaternion: [f64; 4],
    quaternion_order: QuaternionOrder,
}

/// Reads `T_m^r` from a JSON pose file:
/// `{"position_mm": [x, y, z], "quaternion": [..], "quaternion_order": "wxyz"}`
/// (or `"position_m"`; order `"wxyz"` or `"xyzw"`). Unknown keys are
/// errors, so a typo is not silently ignored; errors give line and column.
pub fn parse_pose_json(bytes: &[u8]) -> Result<MeasuredPose, PoseError> {
    let json_err = |e: serde_json::Error| PoseError::Json {
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    };
    let raw: PoseJson = serde_json::from_slice(bytes).map_err(json_err)?;
    let position = match (raw.position_mm, raw.position_m) {
        (Some(p), None) => p.map(|v| v * 1e-3),
        (None, Some(p)) => p,
        _ => {
            return Err(PoseError::Json {
                line: 1,
                column: 1,
                message: "give exactly one of \"position_mm\" and \"position_m\"".into(),
            });
        }
    };
    let (t_m_r, warning) = Pose::from_position_quaternion(
        position,
        raw.quaternion,
        raw.quaternion_order,
        "pose JSON",
    )?;
    Ok(MeasuredPose {
        t_m_r,
        spread: None,
        frames_used: 1,
        frames_missing: 0,
        frames_marker_error: 0,
        warnings: warning.into_iter().collect(),
    })
}

fn rot_x(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), deg.to_radians())
}

fn rot_z(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians())
}

/// `T_r^j` of eq. (3.36): `[Rx(−90°), d_r^j][Rz(−90°), 0]` with
/// `d_r^j = (2, 62, −2)` mm (Table A.4). Rotations are the usual active
/// right-handed matrices.
pub fn default_t_r_j() -> Isometry3<f64> {
    let d = Translation3::new(0.002, 0.062, -0.002);
    Isometry3::from_parts(d, rot_x(-90.0))
        * Isometry3::from_parts(Translation3::identity(), rot_z(-90.0))
}

/// `T_0^m` of eq. (3.37): `[Rz(−90°), d_0^m][Rx(−90°), 0]` with
/// `d_0^m = (−945, −45, 645)` mm (Table A.4).
pub fn default_t_0_m() -> Isometry3<f64> {
    let d = Translation3::new(-0.945, -0.045, 0.645);
    Isometry3::from_parts(d, rot_z(-90.0))
        * Isometry3::from_parts(Translation3::identity(), rot_x(-90.0))
}

/// Eq. (3.38): `T_0^j = T_0^m · T_m^r · T_r^j`.
pub fn object_in_base(
    t_0_m: &Isometry3<f64>,
    t_m_r: &Isometry3<f64>,
    t_r_j: &Isometry3<f64>,
) -> Isometry3<f64> {
    t_0_m * t_m_r * t_r_j
}

#[cfg(test)]
mod tests {
    use super::*;

    const TAKE: &[u8] = include_bytes!("../../../examples/motive_take.csv");
    const POSE_JSON: &[u8] = include_bytes!("../../../examples/pose.json");

    fn opts(name: &str) -> MotiveOptions {
        MotiveOptions {
            rigid_body: name.into(),
            window: FrameWindow::All,
            max_marker_error: 0.001,
        }
    }

    fn take() -> String {
        String::from_utf8(TAKE.to_vec()).unwrap()
    }

    /// The rabbit's pose as written into the example take (mm, w x y z).
    const RABBIT_MM: [f64; 3] = [-52.4, 447.1, 1493.8];
    const RABBIT_Q: [f64; 4] = [0.0, 0.173_648_177_666_930_3, 0.0, -0.984_807_753_012_208];

    fn angle_deg(a: [f64; 4], b: [f64; 4]) -> f64 {
        (2.0 * a
            .iter()
            .zip(b)
            .map(|(x, y)| x * y)
            .sum::<f64>()
            .abs()
            .min(1.0)
            .acos())
        .to_degrees()
    }

    #[test]
    fn example_take_averages_the_rabbit_and_drops_bad_frames() {
        let m = parse_motive_csv(TAKE, &opts("Rabbit")).unwrap();
        // 48 frames: 9, 10, 11 and 30 occluded; 22 and 41 with 2.4–3.1 mm marker error.
        assert_eq!(
            (m.frames_used, m.frames_missing, m.frames_marker_error),
            (42, 4, 2)
        );
        for (got, want) in m.t_m_r.position.iter().zip(RABBIT_MM) {
            assert!((got * 1e3 - want).abs() < 0.05, "{:?}", m.t_m_r.position);
        }
        assert!(angle_deg(m.t_m_r.orientation, RABBIT_Q) < 0.01);
        let s = m.spread.unwrap();
        assert!(
            s.position_std_mm.iter().all(|&v| v > 0.01 && v < 0.1),
            "{s:?}"
        );
        assert!(s.angle_max_deg < 0.1 && s.angle_rms_deg > 0.0, "{s:?}");
        assert!(
            m.warnings
                .iter()
                .any(|w| w.contains("6 of 48 frames dropped")),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn example_take_has_a_second_rigid_body() {
        let m = parse_motive_csv(TAKE, &opts("Pen")).unwrap();
        assert_eq!((m.frames_used, m.frames_missing), (47, 1));
        assert!((m.t_m_r.position[1] - 0.7802).abs() < 1e-4);
    }

    #[test]
    fn window_by_frames_and_by_seconds() {
        let w = MotiveOptions {
            window: FrameWindow::Frames { first: 0, last: 5 },
            ..opts("Rabbit")
        };
        assert_eq!(parse_motive_csv(TAKE, &w).unwrap().frames_used, 6);
        let w = MotiveOptions {
            window: FrameWindow::Seconds {
                start: 0.0,
                end: 0.1,
            },
            ..opts("Rabbit")
        };
        // Frames 0..=12 lie in 0..0.1 s; 9, 10, 11 are occluded.
        assert_eq!(parse_motive_csv(TAKE, &w).unwrap().frames_used, 10);
    }

    #[test]
    fn only_occluded_frames_is_an_error() {
        let w = MotiveOptions {
            window: FrameWindow::Frames { first: 9, last: 11 },
            ..opts("Rabbit")
        };
        let err = parse_motive_csv(TAKE, &w).unwrap_err();
        assert!(
            matches!(
                err,
                PoseError::NoValidFrames {
                    in_window: 3,
                    missing: 3,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn a_header_without_frames_says_so() {
        let text = take();
        let header: String = text
            .lines()
            .take_while(|l| !l.starts_with(|c: char| c.is_ascii_digit()))
            .map(|l| format!("{l}\n"))
            .collect();
        let err = parse_motive_csv(header.as_bytes(), &opts("Rabbit")).unwrap_err();
        assert!(matches!(err, PoseError::NoFrames { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains("has no frames") && !msg.contains("window_s"),
            "{msg}"
        );
    }

    #[test]
    fn raising_the_marker_error_limit_keeps_the_noisy_frames() {
        let o = MotiveOptions {
            max_marker_error: 0.005,
            ..opts("Rabbit")
        };
        let m = parse_motive_csv(TAKE, &o).unwrap();
        assert_eq!((m.frames_used, m.frames_marker_error), (44, 0));
        // The two noisy frames are 3 mm off in y: the spread shows it.
        assert!(m.spread.unwrap().position_max_mm > 2.5);
    }

    #[test]
    fn absent_rigid_body_lists_the_names_present() {
        let err = parse_motive_csv(TAKE, &opts("Bunny")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("\"Bunny\"") && msg.contains("Rabbit, Pen"),
            "{msg}"
        );
    }

    #[test]
    fn empty_and_foreign_files_are_errors() {
        assert!(matches!(
            parse_motive_csv(b"", &opts("Rabbit")),
            Err(PoseError::EmptyMotiveCsv)
        ));
        assert!(matches!(
            parse_motive_csv(b" \r\n\n", &opts("Rabbit")),
            Err(PoseError::EmptyMotiveCsv)
        ));
        let err = parse_motive_csv(b"t,x,y,z\n0,1,2,3\n", &opts("Rabbit")).unwrap_err();
        assert!(
            err.to_string().contains("line 1") && err.to_string().contains("Format Version"),
            "{err}"
        );
        let only_meta = take().lines().next().unwrap().to_string();
        let err = parse_motive_csv(only_meta.as_bytes(), &opts("Rabbit")).unwrap_err();
        assert!(err.to_string().contains("Frame"), "{err}");
    }

    #[test]
    fn euler_exports_are_refused() {
        let t = take().replace("Rotation Type,Quaternion", "Rotation Type,XYZ");
        let err = parse_motive_csv(t.as_bytes(), &opts("Rabbit")).unwrap_err();
        assert!(err.to_string().contains("Quaternion"), "{err}");
    }

    #[test]
    fn metres_are_read_as_metres() {
        let t = take().replace("Length Units,Millimeters", "Length Units,Meters");
        let m = parse_motive_csv(
            t.as_bytes(),
            &MotiveOptions {
                max_marker_error: 1.0,
                ..opts("Rabbit")
            },
        )
        .unwrap();
        assert!((m.t_m_r.position[2] - 1493.8).abs() < 0.05);
    }

    /// Replaces the rabbit's rotation W cell of frame `frame` (column 6).
    fn with_w(frame: usize, w: &str) -> String {
        let mut lines: Vec<String> = take().lines().map(str::to_string).collect();
        let row = 7 + frame;
        let mut cells: Vec<String> = lines[row].split(',').map(str::to_string).collect();
        cells[5] = w.into();
        lines[row] = cells.join(",");
        lines.join("\n")
    }

    #[test]
    fn quaternion_far_from_unit_names_the_line() {
        let t = with_w(3, "0.5");
        let err = parse_motive_csv(t.as_bytes(), &opts("Rabbit")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("line 11") && msg.contains("frame 3") && msg.contains("xyzw"),
            "{msg}"
        );
    }

    #[test]
    fn quaternion_slightly_off_is_normalised_with_a_warning() {
        // |q| = sqrt(1 + 0.02²) ≈ 1.0002: inside the 1e-3 limit.
        let t = with_w(3, "0.020000");
        let m = parse_motive_csv(t.as_bytes(), &opts("Rabbit")).unwrap();
        assert_eq!(m.frames_used, 42);
        assert!(
            m.warnings.iter().any(|w| w.contains("normalised")),
            "{:?}",
            m.warnings
        );
        let n: f64 = m.t_m_r.orientation.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn other_layouts_parent_row_timecode_and_error_in_the_name_row() {
        // Motive 3 style: a Parent row, a TimeCode column, and "Mean Marker
        // Error" as a column name instead of a group name.
        let csv = "Format Version,1.24,Take Name,t,Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global\n\
                   \n\
                   ,Type,,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body\n\
                   ,Name,,Board,Board,Board,Board,Board,Board,Board,Board\n\
                   ,ID,,7,7,7,7,7,7,7,7\n\
                   ,Parent,,,,,,,,,\n\
                   ,,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,\n\
                   Frame,Time (Seconds),TimeCode,X,Y,Z,W,X,Y,Z,Mean Marker Error\n\
                   0,0.000000,15:26:46:12.02,0,0,0,1,0.5,0.25,-1.0,0.0001\n\
                   1,0.008333,15:26:46:12.03,0,0,0,1,0.5,0.25,-1.0,0.0050\n";
        let m = parse_motive_csv(csv.as_bytes(), &opts("Board")).unwrap();
        assert_eq!((m.frames_used, m.frames_marker_error), (1, 1));
        assert_eq!(m.t_m_r.position, [0.5, 0.25, -1.0]);
        assert_eq!(m.t_m_r.orientation, [1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn garbage_cell_names_line_and_column() {
        let t = with_w(0, "abc");
        let err = parse_motive_csv(t.as_bytes(), &opts("Rabbit")).unwrap_err();
        assert!(
            matches!(
                err,
                PoseError::MotiveCell {
                    line: 8,
                    column: 6,
                    ..
                }
            ),
            "{err}"
        );
    }

    #[test]
    fn json_pose_reads_the_example() {
        let m = parse_pose_json(POSE_JSON).unwrap();
        assert!((m.t_m_r.position[0] + 0.0524).abs() < 1e-12);
        assert!(angle_deg(m.t_m_r.orientation, RABBIT_Q) < 1e-3);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    }

    #[test]
    fn json_pose_errors_name_the_place() {
        let err = parse_pose_json(b"{\n  \"position_mm\": [1, 2],\n}").unwrap_err();
        assert!(matches!(err, PoseError::Json { line: 2, .. }), "{err}");
        let err = parse_pose_json(br#"{"position_m":[0,0,0],"quaternion":[1,0,0,0],"quaternion_order":"wxyz","frame":"m"}"#)
            .unwrap_err();
        assert!(err.to_string().contains("frame"), "{err}");
        let err =
            parse_pose_json(br#"{"quaternion":[1,0,0,0],"quaternion_order":"wxyz"}"#).unwrap_err();
        assert!(err.to_string().contains("exactly one"), "{err}");
        let err = parse_pose_json(
            br#"{"position_m":[0,0,0],"quaternion":[2,0,0,0],"quaternion_order":"wxyz"}"#,
        )
        .unwrap_err();
        assert!(matches!(err, PoseError::NotUnit { .. }), "{err}");
    }

    #[test]
    fn inline_quaternion_orders_and_normalisation() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let (a, wa) =
            Pose::from_position_quaternion([0.0; 3], [h, 0.0, 0.0, h], QuaternionOrder::Wxyz, "a")
                .unwrap();
        let (b, _) =
            Pose::from_position_quaternion([0.0; 3], [0.0, 0.0, h, h], QuaternionOrder::Xyzw, "b")
                .unwrap();
        assert!(wa.is_none());
        assert!(angle_deg(a.orientation, b.orientation) < 1e-9);
        let (_, w) = Pose::from_position_quaternion(
            [0.0; 3],
            [1.0005, 0.0, 0.0, 0.0],
            QuaternionOrder::Wxyz,
            "pose.t_m_r",
        )
        .unwrap();
        assert!(w.unwrap().contains("pose.t_m_r"));
        let err = Pose::from_position_quaternion(
            [0.0; 3],
            [0.9, 0.0, 0.0, 0.0],
            QuaternionOrder::Wxyz,
            "pose.t_m_r",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("pose.t_m_r") && err.to_string().contains("0.9"),
            "{err}"
        );
        let err = Pose::from_position_quaternion(
            [f64::NAN, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            QuaternionOrder::Wxyz,
            "p",
        )
        .unwrap_err();
        assert!(matches!(err, PoseError::NonFinite { .. }));
    }

    #[test]
    fn default_chain_by_hand() {
        // With T_m^r = I: R_0^m = Rz(-90)Rx(-90) = [[0,0,1],[-1,0,0],[0,-1,0]],
        // R_r^j = Rx(-90)Rz(-90) = [[0,1,0],[0,0,1],[1,0,0]], so
        // R_0^j = diag(1, -1, -1) and t = R_0^m (2, 62, -2) + (-945, -45, 645)
        // = (-2, -2, -62) + (-945, -45, 645) = (-947, -47, 583) mm.
        let t = object_in_base(&default_t_0_m(), &Isometry3::identity(), &default_t_r_j());
        let r = t.rotation.to_rotation_matrix();
        let expect = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (r[(i, j)] - expect[i][j]).abs() < 1e-12,
                    "R[{i}][{j}] = {}",
                    r[(i, j)]
                );
            }
        }
        let d = t.translation.vector * 1e3;
        assert!(
            (d - Vector3::new(-947.0, -47.0, 583.0)).norm() < 1e-9,
            "{d}"
        );
        // The example pose puts the object upright, turned 20° about z, in front of the robot.
        let m = parse_pose_json(POSE_JSON).unwrap();
        let t = object_in_base(&default_t_0_m(), &m.t_m_r.isometry(), &default_t_r_j());
        let z = t.rotation * Vector3::z();
        assert!(z.z > 0.9999, "{z}");
        let x = t.rotation * Vector3::x();
        assert!((x.y.atan2(x.x).to_degrees() - 20.0).abs() < 0.01);
        let p = t.translation.vector;
        assert!(p.x > 0.4 && p.x < 0.7, "{p}");
    }

    #[test]
    fn pose_isometry_round_trip() {
        let (p, _) = Pose::from_position_quaternion(
            [0.1, -0.2, 0.3],
            [0.5, 0.5, -0.5, 0.5],
            QuaternionOrder::Wxyz,
            "p",
        )
        .unwrap();
        let back = Pose::from_isometry(&p.isometry());
        assert!(angle_deg(p.orientation, back.orientation) < 1e-9);
        assert_eq!(p.position, back.position);
    }
}
