//! Smoothing the tracked arm angle ψ(t) while it is tracked.
//!
//! Why: the tracker steps ψ by up to `max_psi_step` per pose, and each step
//! is a kink in q(t); the `check` stage makes ψ(t) smooth with three passes
//! of a centred box filter ([`box_filter`], ≈ a Gaussian) and solves every
//! pose again at the smoothed ψ. Solving again needs each pose prepared
//! ([`crate::ik::ArmPose`], 640 bytes, the costly part of a solve); done
//! after tracking, every pose was prepared twice (a third of a long plan's
//! path IK). The smoothed ψ at pose `k` depends only on the tracked ψ up
//! to `k + 3 (half + 1)`, so [`Smoother`] filters the tracked ψ as it comes
//! and solves each pose as soon as its smoothed ψ is known, while the
//! tracker still holds its preparation (this block and the one before).
//!
//! Invariant: the result is the same bits as filtering the whole tracked
//! ψ afterwards — [`box_filter`] is the same pass run on a complete input —
//! and solving each pose at it, so a caller may smooth either way.

use super::track::Prepared;
use crate::ik::{ArmPose, GlobalConfig, wrap};
use crate::urdf::N_JOINTS;

/// Centred moving average over `2·half + 1` samples, holding the end values
/// (the trajectory rests at both ends, so ψ's ends stay put).
pub fn box_filter(x: &[f64], half: usize) -> Vec<f64> {
    if half == 0 || x.is_empty() {
        return x.to_vec();
    }
    let mut pass = BoxPass::default();
    let mut out = Vec::with_capacity(x.len());
    pass.advance(x, x.len(), half, &mut out);
    out
}

/// The running sum of one box-filter pass over an input that grows.
#[derive(Default)]
struct BoxPass {
    /// The sum over the window of the next output, once its first window
    /// is in.
    sum: Option<f64>,
}

impl BoxPass {
    /// Appends to `out` every output of the pass over `x` (the first
    /// `x.len()` of `n` inputs) that `x` determines, with the running sum
    /// updated exactly as a pass over the whole input would.
    fn advance(&mut self, x: &[f64], n: usize, half: usize, out: &mut Vec<f64>) {
        let at = |i: isize| i.clamp(0, n as isize - 1) as usize;
        let h = half as isize;
        if self.sum.is_none() {
            if at(h) >= x.len() {
                return;
            }
            self.sum = Some((-h..=h).map(|i| x[at(i)]).sum());
        }
        let width = (2 * half + 1) as f64;
        let Some(sum) = self.sum.as_mut() else {
            return;
        };
        while out.len() < n {
            let i = out.len() as isize;
            let ahead = at(i + h + 1);
            if ahead >= x.len() {
                break;
            }
            out.push(*sum / width);
            *sum += x[ahead] - x[at(i - h)];
        }
    }
}

/// The tracked path smoothed: joints solved at the smoothed ψ.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothedPath {
    /// Joint angles per pose at the smoothed ψ (rad).
    pub joints: Vec<[f64; N_JOINTS]>,
    /// The smoothed ψ per pose, continuous (not wrapped), rad.
    pub arm_angles: Vec<f64>,
}

/// What became of smoothing ψ while tracking ([`super::solve_path_smoothed`]).
#[derive(Clone, Debug, PartialEq)]
pub enum Smoothing {
    /// Every pose solved at the smoothed ψ.
    Done(SmoothedPath),
    /// At some pose the smoothed ψ has no valid solution (a limit or a
    /// singularity the tracked ψ kept clear of): a narrower window may do.
    Missed,
    /// Not asked for (`half` 0), or the filter trails the tracker by more
    /// than the poses it keeps prepared: smooth afterwards.
    NotTried,
}

/// The box filter of [`box_filter`] three times over, and the solves at
/// its output, fed the tracked ψ block by block.
pub(super) struct Smoother {
    half: usize,
    n: usize,
    gc: GlobalConfig,
    /// The tracked ψ so far, made continuous.
    unwrapped: Vec<f64>,
    passes: [BoxPass; 3],
    /// Each pass's output so far; the last is the smoothed ψ.
    out: [Vec<f64>; 3],
    joints: Vec<[f64; N_JOINTS]>,
}

impl Smoother {
    /// A smoother of `n` poses in configuration `gc` whose smoothed ψ the
    /// tracker can still solve while it keeps the last `kept` poses
    /// prepared; `None` if it cannot (see [`Smoothing::NotTried`]).
    pub(super) fn new(half: usize, n: usize, gc: GlobalConfig, kept: usize) -> Option<Self> {
        // the last pass's output trails the input by 3 (half + 1) poses
        (half > 0 && 3 * (half + 1) <= kept).then(|| Self {
            half,
            n,
            gc,
            unwrapped: Vec::with_capacity(n),
            passes: Default::default(),
            out: std::array::from_fn(|_| Vec::with_capacity(n)),
            joints: Vec::with_capacity(n),
        })
    }

    /// Takes the next tracked arm angles and solves every pose whose
    /// smoothed ψ they settle; `prepared(k)` is pose `k`'s preparation
    /// (the tracker's, every pose from the first unsolved one on). `Err`
    /// if a smoothed ψ has no valid solution.
    pub(super) fn feed<'a>(
        &mut self,
        tracked: &[f64],
        prepared: impl Fn(usize) -> &'a Prepared,
    ) -> Result<(), ()> {
        for &a in tracked {
            let v = match self.unwrapped.last() {
                Some(&prev) => prev + wrap(a - prev),
                None => a,
            };
            self.unwrapped.push(v);
        }
        let [p0, p1, p2] = &mut self.passes;
        let [o0, o1, o2] = &mut self.out;
        p0.advance(&self.unwrapped, self.n, self.half, o0);
        p1.advance(o0, self.n, self.half, o1);
        p2.advance(o1, self.n, self.half, o2);
        let first = self.joints.len();
        for (k, &psi) in o2.iter().enumerate().skip(first) {
            let arm: &ArmPose = match prepared(k) {
                Some(Ok(arm)) => arm,
                _ => return Err(()),
            };
            let q = arm.solve_checked(psi, self.gc).map_err(|_| ())?;
            self.joints.push(q.into());
        }
        Ok(())
    }

    /// The smoothed path, once every pose is fed and solved.
    pub(super) fn finish(self) -> Smoothing {
        if self.joints.len() == self.n {
            let [_, _, arm_angles] = self.out;
            Smoothing::Done(SmoothedPath {
                joints: self.joints,
                arm_angles,
            })
        } else {
            Smoothing::Missed
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_filter_keeps_constants_and_ends() {
        assert_eq!(box_filter(&[2.0; 7], 3), vec![2.0; 7]);
        let ramp: Vec<f64> = (0..11).map(|i| i as f64).collect();
        let f = box_filter(&ramp, 2);
        assert_eq!(f[5], 5.0);
        assert!(f[0] > 0.0 && f[0] < 1.0, "held ends: {}", f[0]);
    }

    #[test]
    fn a_pass_fed_piece_by_piece_gives_the_whole_pass_bit_for_bit() {
        let x: Vec<f64> = (0..500)
            .map(|i| (i as f64 * 0.37).sin() * 3.0 + i as f64 * 1e-3)
            .collect();
        for half in [1, 2, 7, 80] {
            let whole = box_filter(&box_filter(&box_filter(&x, half), half), half);
            let mut passes: [BoxPass; 3] = Default::default();
            let mut out: [Vec<f64>; 3] = Default::default();
            for end in (13..x.len()).step_by(37).chain([x.len()]) {
                let [p0, p1, p2] = &mut passes;
                let [o0, o1, o2] = &mut out;
                p0.advance(&x[..end], x.len(), half, o0);
                p1.advance(o0, x.len(), half, o1);
                p2.advance(o1, x.len(), half, o2);
                assert!(
                    o2.len() + 3 * (half + 1) >= end.min(x.len() - 1),
                    "{half}: lags"
                );
            }
            let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<u64>>();
            assert_eq!(bits(&out[2]), bits(&whole), "half {half}");
        }
    }
}
