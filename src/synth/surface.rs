//! Surface models of the generated sequences: where material point (s, t) of the sheet is at frame k.
//!
//! The sheet is a W x H rectangle of material coordinates `(s, t)` in metres, `s` in [0, W] along
//! its long side and `t` in [0, H] along its short side. Each kind first shapes the sheet in a local
//! frame centred on the sheet (x along `s`, y along `t`, z its normal, pointing away from the
//! camera), then moves it by a rigid pose into the camera frame (metres; x right, y down, z forward),
//! around 1 m in front of the camera. The models are closed-form functions of the frame index, so
//! the ground truth is exact at every material point, not only at the grid's vertices.

use super::SynthKind;
use crate::grid::{vec3, Grid};

/// A rigid motion: `p -> rotation * p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation matrix, row-major 3x3.
    pub rotation: [[f64; 3]; 3],
    /// Translation, metres.
    pub translation: [f64; 3],
}

impl Pose {
    /// The pose rotating by the rotation vector `r` (axis times angle, radians; Rodrigues' formula),
    /// then translating by `t` (metres).
    pub fn from_rotation_vector(r: [f64; 3], t: [f64; 3]) -> Pose {
        let angle = vec3::norm(r);
        let (s, c) = angle.sin_cos();
        let k = if angle > 0.0 {
            vec3::scale(r, 1.0 / angle)
        } else {
            [1.0, 0.0, 0.0]
        };
        let v = 1.0 - c;
        let rotation = [
            [
                c + k[0] * k[0] * v,
                k[0] * k[1] * v - k[2] * s,
                k[0] * k[2] * v + k[1] * s,
            ],
            [
                k[1] * k[0] * v + k[2] * s,
                c + k[1] * k[1] * v,
                k[1] * k[2] * v - k[0] * s,
            ],
            [
                k[2] * k[0] * v - k[1] * s,
                k[2] * k[1] * v + k[0] * s,
                c + k[2] * k[2] * v,
            ],
        ];
        Pose {
            rotation,
            translation: t,
        }
    }

    /// Applies the pose to a point (metres).
    #[inline]
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let m = &self.rotation;
        vec3::add(
            [vec3::dot(m[0], p), vec3::dot(m[1], p), vec3::dot(m[2], p)],
            self.translation,
        )
    }
}

/// A smooth Lissajous-like path: per axis `amplitude * sin(frequency * k + phase)`.
struct Path {
    amplitude: [f64; 3],
    frequency: [f64; 3],
    phase: [f64; 3],
}

impl Path {
    fn at(&self, k: f64) -> [f64; 3] {
        let f = |i: usize| self.amplitude[i] * (self.frequency[i] * k + self.phase[i]).sin();
        [f(0), f(1), f(2)]
    }
}

/// Rigid motion of one kind: a translation path around (0, 0, `depth`) and a rotation-vector path.
struct Motion {
    depth: f64,
    translation: Path,
    rotation: Path,
}

impl Motion {
    fn pose(&self, k: f64) -> Pose {
        let t = self.translation.at(k);
        Pose::from_rotation_vector(self.rotation.at(k), [t[0], t[1], self.depth + t[2]])
    }
}

/// Flat: about 2.5 cm and 3 degrees between frames, tilts up to 20 degrees.
const FLAT_MOTION: Motion = Motion {
    depth: 1.0,
    translation: Path {
        amplitude: [0.15, 0.09, 0.08],
        frequency: [0.16, 0.21, 0.13],
        phase: [0.3, 1.1, 2.0],
    },
    rotation: Path {
        amplitude: [0.30, 0.35, 0.25],
        frequency: [0.16, 0.13, 0.10],
        phase: [0.5, 2.3, 4.0],
    },
};

/// Bend: moderate motion, so that the bent sheet never turns its edges away from the camera.
const BEND_MOTION: Motion = Motion {
    depth: 1.0,
    translation: Path {
        amplitude: [0.08, 0.05, 0.05],
        frequency: [0.12, 0.15, 0.10],
        phase: [0.7, 1.9, 0.4],
    },
    rotation: Path {
        amplitude: [0.15, 0.15, 0.20],
        frequency: [0.11, 0.09, 0.07],
        phase: [1.0, 2.0, 3.0],
    },
};

/// Wave: moderate motion on top of the wave and the stretch.
const WAVE_MOTION: Motion = Motion {
    depth: 1.0,
    translation: Path {
        amplitude: [0.07, 0.05, 0.05],
        frequency: [0.13, 0.17, 0.11],
        phase: [0.2, 1.3, 2.5],
    },
    rotation: Path {
        amplitude: [0.20, 0.20, 0.15],
        frequency: [0.12, 0.10, 0.08],
        phase: [0.9, 2.2, 3.7],
    },
};

/// Arc of the Bend at its flattest and at its strongest, radians (45 and 110 degrees).
const BEND_ARC: [f64; 2] = [
    45.0 * std::f64::consts::PI / 180.0,
    110.0 * std::f64::consts::PI / 180.0,
];
/// Frames of one full cycle of the Bend's arc.
const BEND_PERIOD: f64 = 48.0;
/// Blanket: moderate motion, slower than the Wave's.
const BLANKET_MOTION: Motion = Motion {
    depth: 1.0,
    translation: Path {
        amplitude: [0.06, 0.04, 0.05],
        frequency: [0.11, 0.14, 0.09],
        phase: [1.2, 0.4, 2.9],
    },
    rotation: Path {
        amplitude: [0.18, 0.18, 0.12],
        frequency: [0.10, 0.12, 0.07],
        phase: [0.3, 1.6, 4.4],
    },
};
/// Largest local in-plane stretch of the Blanket along `s` and `t` (7% and 4%).
const BLANKET_STRETCH: [f64; 2] = [0.07, 0.04];
/// Sag of the Blanket's centre, metres, at its least and most.
const BLANKET_SAG: [f64; 2] = [0.015, 0.035];
/// Arc of the Roll at its flattest and at its tightest, radians (120 and 200 degrees).
const ROLL_ARC: [f64; 2] = [
    120.0 * std::f64::consts::PI / 180.0,
    200.0 * std::f64::consts::PI / 180.0,
];

/// Roll: gentle motion, so that how much of the roll turns away is set by its arc.
const ROLL_MOTION: Motion = Motion {
    depth: 1.0,
    translation: Path {
        amplitude: [0.06, 0.04, 0.04],
        frequency: [0.12, 0.15, 0.10],
        phase: [0.7, 1.9, 0.4],
    },
    rotation: Path {
        amplitude: [0.06, 0.06, 0.15],
        frequency: [0.11, 0.09, 0.07],
        phase: [1.0, 2.0, 3.0],
    },
};
/// Wave amplitude range, metres.
const WAVE_AMPLITUDE: [f64; 2] = [0.015, 0.025];
/// Wavelength of the Wave, metres.
const WAVELENGTH: f64 = 0.25;
/// Phase advance of the travelling wave per frame, radians.
const WAVE_SPEED: f64 = 0.35;
/// Largest in-plane stretch of the Wave along `s` and `t` (10% and 5%).
const WAVE_STRETCH: [f64; 2] = [0.10, 0.05];
/// Frames of one full stretch cycle.
const STRETCH_PERIOD: f64 = 40.0;

/// 0 at k = 0, rising smoothly to 1 at half a period and back to 0.
fn cycle(k: f64, period: f64, phase: f64) -> f64 {
    0.5 * (1.0 - (std::f64::consts::TAU * k / period + phase).cos())
}

/// The local (pre-pose) shape of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    Flat,
    /// Rolled around a cylinder whose axis lies in the sheet's plane at angle `axis_angle` (radians)
    /// from the t direction and `axis_offset` (metres) from the sheet's centre.
    Bend {
        curvature: f64,
        axis_angle: f64,
        axis_offset: f64,
    },
    /// A generalised cylinder ([`super::developable`]): lines across an axis at `axis_angle`
    /// (radians from the t direction) bent into `profile`, lines along it straight.
    Developable {
        profile: super::developable::Profile,
        axis_angle: f64,
    },
    /// Height `amplitude * sin(wave_vector . (x, y) - phase)` over the stretched plane.
    Wave {
        amplitude: f64,
        wave_vector: [f64; 2],
        phase: f64,
        stretch: [f64; 2],
    },
    /// Sag `sag * cos(pi x / W') cos(pi y / H')` over a plane stretched unevenly: the local
    /// stretch along `s` is `stretch[0] * (1 + cos(2 pi s / W + shift)) / 2`, from 0 to
    /// `stretch[0]`, and likewise along `t`.
    Blanket {
        sag: f64,
        stretch: [f64; 2],
        shift: f64,
    },
}

/// The sheet at one frame: evaluates the camera-frame position of any material point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceFrame {
    width: f64,
    height: f64,
    shape: Shape,
    pose: Pose,
}

impl SurfaceFrame {
    /// The sheet of `kind` at frame `frame`, `width` x `height` metres.
    pub fn new(kind: SynthKind, frame: usize, width: f64, height: f64) -> SurfaceFrame {
        let k = frame as f64;
        let (shape, pose) = match kind {
            SynthKind::Flat => (Shape::Flat, FLAT_MOTION.pose(k)),
            SynthKind::Bend => {
                let arc = BEND_ARC[0] + (BEND_ARC[1] - BEND_ARC[0]) * cycle(k, BEND_PERIOD, 0.0);
                let shape = Shape::Bend {
                    curvature: arc / width,
                    axis_angle: 0.15 * (0.08 * k).sin(),
                    axis_offset: 0.03 * (0.1 * k + 0.5).sin(),
                };
                (shape, BEND_MOTION.pose(k))
            }
            SynthKind::Roll => {
                // Negative curvature: the ends curl away from the camera, over the roll's top.
                let arc = ROLL_ARC[0] + (ROLL_ARC[1] - ROLL_ARC[0]) * cycle(k, BEND_PERIOD, 0.0);
                let shape = Shape::Bend {
                    curvature: -arc / width,
                    axis_angle: 0.1 * (0.08 * k).sin(),
                    axis_offset: 0.0,
                };
                (shape, ROLL_MOTION.pose(k))
            }
            SynthKind::Wave => {
                let direction = 15f64.to_radians();
                let n = std::f64::consts::TAU / WAVELENGTH;
                let shape = Shape::Wave {
                    amplitude: WAVE_AMPLITUDE[0]
                        + (WAVE_AMPLITUDE[1] - WAVE_AMPLITUDE[0]) * cycle(k, 30.0, 0.0),
                    wave_vector: [n * direction.cos(), n * direction.sin()],
                    phase: WAVE_SPEED * k,
                    stretch: [
                        WAVE_STRETCH[0] * cycle(k, STRETCH_PERIOD, 0.0),
                        WAVE_STRETCH[1] * cycle(k, STRETCH_PERIOD, 1.0),
                    ],
                };
                (shape, WAVE_MOTION.pose(k))
            }
            SynthKind::Blanket => {
                let shape = Shape::Blanket {
                    sag: BLANKET_SAG[0] + (BLANKET_SAG[1] - BLANKET_SAG[0]) * cycle(k, 34.0, 0.0),
                    stretch: [
                        BLANKET_STRETCH[0] * cycle(k, STRETCH_PERIOD, 0.0),
                        BLANKET_STRETCH[1] * cycle(k, STRETCH_PERIOD, 1.3),
                    ],
                    shift: 0.6 * (0.05 * k).sin(),
                };
                (shape, BLANKET_MOTION.pose(k))
            }
            SynthKind::Curl => {
                let shape = Shape::Developable {
                    profile: super::developable::curl(k, width),
                    axis_angle: 0.1 * (0.07 * k).sin(),
                };
                (shape, BEND_MOTION.pose(k + 7.0))
            }
            SynthKind::IsoWave => {
                let shape = Shape::Developable {
                    profile: super::developable::wave(k),
                    axis_angle: 15f64.to_radians(),
                };
                (shape, WAVE_MOTION.pose(k))
            }
        };
        SurfaceFrame {
            width,
            height,
            shape,
            pose,
        }
    }

    /// The rigid part of this frame's motion (local sheet frame to camera frame).
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Position in the sheet's local frame (metres) of material point `(s, t)`.
    pub fn local_point(&self, s: f64, t: f64) -> [f64; 3] {
        let x = s - 0.5 * self.width;
        let y = t - 0.5 * self.height;
        match self.shape {
            Shape::Flat => [x, y, 0.0],
            Shape::Bend {
                curvature,
                axis_angle,
                axis_offset,
            } => {
                // (a, b): across and along the cylinder's axis; u is the arc length from the line
                // where the sheet touches the cylinder, so the map is an isometry.
                let (sn, cs) = axis_angle.sin_cos();
                let a = x * cs + y * sn;
                let b = -x * sn + y * cs;
                let u = a - axis_offset;
                let (across, normal) = if curvature.abs() < 1e-12 {
                    (u, 0.0)
                } else {
                    let (su, cu) = (curvature * u).sin_cos();
                    (su / curvature, -(1.0 - cu) / curvature)
                };
                let a2 = axis_offset + across;
                [a2 * cs - b * sn, a2 * sn + b * cs, normal]
            }
            Shape::Developable {
                profile,
                axis_angle,
            } => {
                let (sn, cs) = axis_angle.sin_cos();
                let a = x * cs + y * sn;
                let b = -x * sn + y * cs;
                let [across, normal] = profile.point(a);
                [across * cs - b * sn, across * sn + b * cs, normal]
            }
            Shape::Wave {
                amplitude,
                wave_vector,
                phase,
                stretch,
            } => [
                x * (1.0 + stretch[0]),
                y * (1.0 + stretch[1]),
                amplitude * (wave_vector[0] * x + wave_vector[1] * y - phase).sin(),
            ],
            Shape::Blanket {
                sag,
                stretch,
                shift,
            } => {
                // x' = integral of (1 + e(s)) ds, centred: e(s) = e0 (1 + cos(2 pi s / W + shift)) / 2.
                let tau = std::f64::consts::TAU;
                let warp = |q: f64, size: f64, e: f64| {
                    let a = tau / size;
                    let f = |q: f64| q * (1.0 + 0.5 * e) + 0.5 * e * (a * q + shift).sin() / a;
                    f(q) - 0.5 * (f(0.0) + f(size))
                };
                let (xs, ys) = (
                    warp(s, self.width, stretch[0]),
                    warp(t, self.height, stretch[1]),
                );
                let (wx, wy) = (
                    self.width * (1.0 + 0.5 * stretch[0]),
                    self.height * (1.0 + 0.5 * stretch[1]),
                );
                let pi = std::f64::consts::PI;
                [xs, ys, sag * (pi * xs / wx).cos() * (pi * ys / wy).cos()]
            }
        }
    }

    /// Camera-frame position (metres) of material point `(s, t)`, `s` in [0, W], `t` in [0, H].
    pub fn point(&self, s: f64, t: f64) -> [f64; 3] {
        self.pose.apply(self.local_point(s, t))
    }

    /// The dense material grid: `rows` x `cols` vertices, vertex `(i, j)` at material point
    /// `s = j / (cols - 1) * W`, `t = i / (rows - 1) * H`. Needs `rows, cols >= 2`.
    pub fn grid(&self, rows: usize, cols: usize) -> Grid {
        let mut positions = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            let t = i as f64 / (rows - 1) as f64 * self.height;
            for j in 0..cols {
                let s = j as f64 / (cols - 1) as f64 * self.width;
                positions.push(self.point(s, t));
            }
        }
        Grid {
            rows,
            cols,
            positions,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 0.32;
    const H: f64 = 0.24;

    fn rotation_angle(a: &Pose, b: &Pose) -> f64 {
        // trace(A^T B) = 1 + 2 cos(angle)
        let mut tr = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                tr += a.rotation[i][j] * b.rotation[i][j];
            }
        }
        ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
    }

    #[test]
    fn bend_curl_and_isowave_are_isometric() {
        // The metric tensor of the map (s, t) -> p is the identity everywhere.
        for (kind, frame) in [SynthKind::Bend, SynthKind::Curl, SynthKind::IsoWave]
            .into_iter()
            .flat_map(|k| [0, 7, 24, 40].map(|f| (k, f)))
        {
            let f = SurfaceFrame::new(kind, frame, W, H);
            let h = 1e-6;
            for &(s, t) in &[(0.01, 0.02), (0.16, 0.12), (0.31, 0.23), (0.05, 0.2)] {
                let ds = vec3::scale(vec3::sub(f.point(s + h, t), f.point(s - h, t)), 0.5 / h);
                let dt = vec3::scale(vec3::sub(f.point(s, t + h), f.point(s, t - h)), 0.5 / h);
                assert!((vec3::norm(ds) - 1.0).abs() < 1e-6);
                assert!((vec3::norm(dt) - 1.0).abs() < 1e-6);
                assert!(vec3::dot(ds, dt).abs() < 1e-6);
            }
            // Row and column polylines of the dense grid have the sheet's lengths.
            let g = f.grid(49, 65);
            for i in [0, 24, 48] {
                let len: f64 = (1..65)
                    .map(|j| vec3::dist(g.at(i, j), g.at(i, j - 1)))
                    .sum();
                assert!((len / W - 1.0).abs() < 1e-3, "row {i} length {len}");
            }
            for j in [0, 32, 64] {
                let len: f64 = (1..49)
                    .map(|i| vec3::dist(g.at(i, j), g.at(i - 1, j)))
                    .sum();
                assert!((len / H - 1.0).abs() < 1e-3, "column {j} length {len}");
            }
        }
    }

    #[test]
    fn bend_first_frame_is_visibly_bent() {
        let g = SurfaceFrame::new(SynthKind::Bend, 0, W, H).grid(49, 65);
        let (a, b, m) = (g.at(24, 0), g.at(24, 64), g.at(24, 32));
        let chord = vec3::sub(b, a);
        let off = vec3::sub(m, a);
        let along = vec3::scale(chord, vec3::dot(off, chord) / vec3::norm2(chord));
        let sag = vec3::norm(vec3::sub(off, along));
        assert!(sag > 0.02, "sag {sag}");
    }

    #[test]
    fn flat_is_rigid_with_several_cm_and_degrees_between_frames() {
        let g0 = SurfaceFrame::new(SynthKind::Flat, 0, W, H).grid(13, 17);
        let mut steps = Vec::new();
        let mut turns = Vec::new();
        for k in 1..30 {
            let gk = SurfaceFrame::new(SynthKind::Flat, k, W, H).grid(13, 17);
            for a in (0..g0.len()).step_by(7) {
                for b in (0..g0.len()).step_by(5) {
                    let d0 = vec3::dist(g0.positions[a], g0.positions[b]);
                    let dk = vec3::dist(gk.positions[a], gk.positions[b]);
                    assert!((d0 - dk).abs() < 1e-12);
                }
            }
            let p = SurfaceFrame::new(SynthKind::Flat, k - 1, W, H).pose();
            let q = SurfaceFrame::new(SynthKind::Flat, k, W, H).pose();
            steps.push(vec3::dist(p.translation, q.translation));
            turns.push(rotation_angle(&p, &q).to_degrees());
        }
        let step = steps.iter().sum::<f64>() / steps.len() as f64;
        let turn = turns.iter().sum::<f64>() / turns.len() as f64;
        assert!((0.015..0.035).contains(&step), "mean step {step} m");
        assert!((2.0..4.5).contains(&turn), "mean turn {turn} deg");
    }

    #[test]
    fn wave_stretches() {
        let rest = W / 64.0;
        let mut worst: f64 = 0.0;
        for k in 0..30 {
            let g = SurfaceFrame::new(SynthKind::Wave, k, W, H).grid(49, 65);
            for i in 0..49 {
                for j in 1..65 {
                    let d = vec3::dist(g.at(i, j), g.at(i, j - 1));
                    worst = worst.max((d / rest - 1.0).abs());
                }
            }
        }
        assert!(worst > 0.03, "largest edge change {worst}");
    }

    #[test]
    fn blanket_stretches_unevenly_up_to_seven_percent() {
        let rest = W / 64.0;
        let (mut worst, mut least): (f64, f64) = (0.0, f64::INFINITY);
        for k in 0..60 {
            let f = SurfaceFrame::new(SynthKind::Blanket, k, W, H);
            // In-plane stretch of the local map along s, per column, at the middle row.
            let l = |j: usize| {
                let (a, b) = (
                    f.local_point(j as f64 * rest, 0.12),
                    f.local_point((j + 1) as f64 * rest, 0.12),
                );
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() / rest - 1.0
            };
            let per_column: Vec<f64> = (0..64).map(l).collect();
            let hi = per_column.iter().cloned().fold(f64::MIN, f64::max);
            let lo = per_column.iter().cloned().fold(f64::MAX, f64::min);
            worst = worst.max(hi);
            if k == 20 {
                least = lo;
            }
        }
        assert!((0.065..=0.0701).contains(&worst), "largest stretch {worst}");
        assert!(
            least < 0.01,
            "the stretch is uneven: least {least} at frame 20"
        );
    }

    #[test]
    fn sheet_stays_in_view_and_in_depth_range() {
        let (fx, cx, cy) = (525.0, 319.5, 239.5);
        for kind in SynthKind::ALL {
            for k in 0..120 {
                let g = SurfaceFrame::new(kind, k, W, H).grid(13, 17);
                for p in &g.positions {
                    assert!((0.8..1.2).contains(&p[2]), "{kind} frame {k}: z {}", p[2]);
                    let u = fx * p[0] / p[2] + cx;
                    let v = fx * p[1] / p[2] + cy;
                    assert!(
                        u > 5.0 && u < 634.0 && v > 5.0 && v < 474.0,
                        "{kind} frame {k} leaves view"
                    );
                }
            }
        }
    }
}
