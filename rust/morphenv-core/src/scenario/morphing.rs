//! The morphing schedule: the span ratio as ramps over time.

use crate::error::{Error, Result, check};

/// Shape of a morphing ramp from one span ratio to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RampShape {
    /// `3x^2 - 2x^3`: zero rate at both ends (the paper scenario).
    Smoothstep,
    /// Constant rate.
    Linear,
}

impl RampShape {
    /// The spellings [`RampShape::by_name`] accepts.
    pub const NAMES: [&'static str; 2] = ["smoothstep", "linear"];

    /// The shape named `smoothstep` or `linear`; any other name is refused, listing those.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "smoothstep" => Ok(RampShape::Smoothstep),
            "linear" => Ok(RampShape::Linear),
            other => Err(Error::unknown("shape", other, &Self::NAMES)),
        }
    }

    /// Value and slope at `x` in `[0, 1]`.
    #[inline]
    fn eval(self, x: f64) -> (f64, f64) {
        match self {
            RampShape::Smoothstep => (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x)),
            RampShape::Linear => (x, 1.0),
        }
    }
}

/// One morphing manoeuvre: from the span ratio in force at `onset` to `target` over `duration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorphSegment {
    /// Start time, s.
    pub onset: f64,
    /// Length of the ramp, s (> 0).
    pub duration: f64,
    /// Span ratio at the end of the ramp, in `[1, span_max]` of the vehicle.
    pub target: f64,
    /// How the span moves between the two.
    pub shape: RampShape,
}

/// The span ratio `xi(t)` as a list of ramps from an initial value.
#[derive(Debug, Clone, PartialEq)]
pub struct MorphingSchedule {
    /// Span ratio before the first ramp. Default 1 (State I).
    pub initial: f64,
    /// Ramps in time order, not overlapping.
    pub segments: Vec<MorphSegment>,
}

impl Default for MorphingSchedule {
    fn default() -> Self {
        MorphingSchedule {
            initial: 1.0,
            segments: Vec::new(),
        }
    }
}

impl MorphingSchedule {
    /// The paper's phases: State I to II over 10-13 s, back over 23-26 s, smoothstep ramps.
    pub fn paper() -> Self {
        let ramp = |onset, target| MorphSegment {
            onset,
            duration: 3.0,
            target,
            shape: RampShape::Smoothstep,
        };
        MorphingSchedule {
            initial: 1.0,
            segments: vec![ramp(10.0, 1.5), ramp(23.0, 1.0)],
        }
    }

    /// Refuses (naming the segment's field) an initial value or target outside `[1, span_max]`, a
    /// negative onset, a non-positive duration, or ramps out of order or overlapping.
    pub fn validate(&self, span_max: f64) -> Result<()> {
        check::in_closed("morphing.initial", self.initial, 1.0, span_max)?;
        let mut end = f64::NEG_INFINITY;
        for (i, s) in self.segments.iter().enumerate() {
            let name = |field: &str| format!("morphing.segments[{i}].{field}");
            check::non_negative(format_args!("morphing.segments[{i}].onset"), s.onset)?;
            check::positive(format_args!("morphing.segments[{i}].duration"), s.duration)?;
            check::in_closed(format_args!("morphing.segments[{i}].target"), s.target, 1.0, span_max)?;
            if s.onset < end {
                return Err(Error::invalid(
                    name("onset"),
                    s.onset,
                    format!("[{end}, inf): segments must not overlap"),
                ));
            }
            end = s.onset + s.duration;
        }
        Ok(())
    }

    /// Span ratio and its rate at time `t`.
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64) {
        let mut from = self.initial;
        for s in &self.segments {
            if t < s.onset {
                break;
            }
            if t < s.onset + s.duration {
                let (value, slope) = s.shape.eval((t - s.onset) / s.duration);
                return (from + (s.target - from) * value, (s.target - from) * slope / s.duration);
            }
            from = s.target;
        }
        (from, 0.0)
    }

    /// [`MorphingSchedule::at`] at three ascending times, as the RK4 stages of one step need:
    /// the same values, bit for bit, with one search for the piece (hold or ramp) they share and
    /// no division at all while the span is held, which is most of the time.
    #[inline]
    pub fn at_ascending(&self, times: [f64; 3]) -> [(f64, f64); 3] {
        let [first, _, last] = times;
        let mut from = self.initial;
        for s in &self.segments {
            if first < s.onset {
                if last < s.onset {
                    return [(from, 0.0); 3];
                }
                return times.map(|t| self.at(t));
            }
            let end = s.onset + s.duration;
            if first < end {
                if last < end {
                    return times.map(|t| {
                        let (value, slope) = s.shape.eval((t - s.onset) / s.duration);
                        (from + (s.target - from) * value, (s.target - from) * slope / s.duration)
                    });
                }
                return times.map(|t| self.at(t));
            }
            from = s.target;
        }
        [(from, 0.0); 3]
    }

    /// The span ratio held over the whole of `[first, last]`, when no ramp touches it: then
    /// [`MorphingSchedule::at_ascending`] gives `(span, 0)` at every stage time of every step in
    /// it, by the same search.
    #[inline]
    pub fn held_over(&self, first: f64, last: f64) -> Option<f64> {
        let mut from = self.initial;
        for s in &self.segments {
            if first < s.onset {
                return (last < s.onset).then_some(from);
            }
            if first < s.onset + s.duration {
                return None;
            }
            from = s.target;
        }
        Some(from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morphing_at_ascending_times_is_at_each_time_bit_for_bit() {
        let mut schedule = MorphingSchedule::paper();
        schedule.segments.push(MorphSegment {
            onset: 30.0,
            duration: 0.004,
            target: 1.2,
            shape: RampShape::Linear,
        });
        let h = 0.01;
        // Every step of 40 s, so the stage times fall before, inside, across and after ramps
        // (the last ramp is shorter than a step).
        for k in 0..4000 {
            let t0 = k as f64 * h;
            let times = [t0, t0 + 0.5 * h, t0 + h];
            let got = schedule.at_ascending(times);
            for (t, (span, rate)) in times.into_iter().zip(got) {
                let (span_ref, rate_ref) = schedule.at(t);
                assert_eq!(
                    (span.to_bits(), rate.to_bits()),
                    (span_ref.to_bits(), rate_ref.to_bits()),
                    "t = {t}"
                );
            }
        }
    }
}
