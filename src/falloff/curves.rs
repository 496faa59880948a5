//! Transition curves: eq. 5 of Ilie, Negrescu and Stanomir, §3 — the weight of ring k of
//! a border node with Nr rings — plus smoothstep and convex mixes (docs/method.md §3).
//!
//! Every curve is a function of T_l(k) = (Nr + 1 − k)/(Nr + 1), so it gives 1 at k = 0 (the
//! selection), falls monotonically, and gives 0 past Nr. Weights have no unit and lie in
//! [0, 1]; a [`Curve`] mix keeps that because its coefficients are normalised to sum 1.

/// T_l(k) = (Nr + 1 − k) / (Nr + 1) (eq. 5, linear transition curve).
///
/// k is the ring index, 1..=Nr; it is clamped to 0..=Nr + 1, so k = 0 (the selection)
/// gives 1 and any k past Nr gives 0. Every curve below is built on this one.
pub fn linear(k: u32, nr: u32) -> f32 {
    let nr = f64::from(nr);
    let k = f64::from(k).min(nr + 1.0);
    ((nr + 1.0 - k) / (nr + 1.0)) as f32
}

/// T_s(k) = sin(T_l(k) · π/2) (eq. 5, sine transition curve): stays high near the
/// selection, then drops.
pub fn sine(k: u32, nr: u32) -> f32 {
    (f64::from(linear(k, nr)) * std::f64::consts::FRAC_PI_2).sin() as f32
}

/// T_c(k) = 1 − cos(T_l(k) · π/2) (eq. 5, cosine transition curve): drops quickly near the
/// selection, then lingers.
pub fn cosine(k: u32, nr: u32) -> f32 {
    (1.0 - (f64::from(linear(k, nr)) * std::f64::consts::FRAC_PI_2).cos()) as f32
}

/// 3t² − 2t³ of t = T_l(k) (docs/method.md §3; not in the paper): flat at both ends of the
/// transition.
pub fn smoothstep(k: u32, nr: u32) -> f32 {
    let t = f64::from(linear(k, nr));
    (t * t * (3.0 - 2.0 * t)) as f32
}

/// One of the transition curves a [`Curve`] mixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CurveShape {
    /// [`linear`], T_l of eq. 5.
    Linear,
    /// [`sine`], T_s of eq. 5.
    Sine,
    /// [`cosine`], T_c of eq. 5.
    Cosine,
    /// [`smoothstep`] of T_l.
    Smoothstep,
}

impl CurveShape {
    /// Every shape, in the order a [`Curve`] stores their coefficients.
    pub const ALL: [CurveShape; 4] = [CurveShape::Linear, CurveShape::Sine, CurveShape::Cosine, CurveShape::Smoothstep];

    /// The recipe name: `linear`, `sine`, `cosine` or `smoothstep`.
    pub fn name(self) -> &'static str {
        match self {
            CurveShape::Linear => "linear",
            CurveShape::Sine => "sine",
            CurveShape::Cosine => "cosine",
            CurveShape::Smoothstep => "smoothstep",
        }
    }

    /// The weight of ring k of Nr under this shape alone.
    pub fn eval(self, k: u32, nr: u32) -> f32 {
        match self {
            CurveShape::Linear => linear(k, nr),
            CurveShape::Sine => sine(k, nr),
            CurveShape::Cosine => cosine(k, nr),
            CurveShape::Smoothstep => smoothstep(k, nr),
        }
    }

    /// This shape at a given T_l = `t` (clamped to [0, 1]; NaN gives 0) rather than at a
    /// ring: the `geodesic` rule's T_l = 1 − dist/reach. The same formulas as the ring
    /// functions, so `eval_at(linear(k, nr))` is `eval(k, nr)` to the bit.
    pub fn eval_at(self, t: f32) -> f32 {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let x = f64::from(t);
        match self {
            CurveShape::Linear => t,
            CurveShape::Sine => (x * std::f64::consts::FRAC_PI_2).sin() as f32,
            CurveShape::Cosine => (1.0 - (x * std::f64::consts::FRAC_PI_2).cos()) as f32,
            CurveShape::Smoothstep => (x * x * (3.0 - 2.0 * x)) as f32,
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for CurveShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a curve mix was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CurveError {
    /// A coefficient is negative, NaN or infinite.
    #[error(
        "transition curve coefficient `{shape}: {value}` is invalid; \
         coefficients must be finite and not negative"
    )]
    InvalidCoefficient {
        /// The curve the coefficient belongs to.
        shape: CurveShape,
        /// The coefficient as given.
        value: f32,
    },
    /// No coefficient is positive, so there is nothing to normalise.
    #[error("every transition curve coefficient is zero; give at least one curve a positive weight")]
    AllZero,
}

/// A transition curve: a mix of [`CurveShape`]s with non-negative coefficients that sum
/// to 1 (the paper allows "any linear combination" of its three curves; docs/method.md §3
/// keeps the mix convex so weights stay in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curve {
    /// Indexed by [`CurveShape::index`]; finite, ≥ 0, summing to 1 up to rounding.
    coefficients: [f32; 4],
}

impl Curve {
    /// One shape alone.
    pub const fn pure(shape: CurveShape) -> Curve {
        let mut coefficients = [0.0; 4];
        coefficients[shape as usize] = 1.0;
        Curve { coefficients }
    }

    /// A mix such as `{linear: 0.25, sine: 0.75}`. Coefficients are normalised to sum 1, so
    /// `{linear: 1, sine: 3}` is the same curve; a shape given twice adds up.
    ///
    /// # Errors
    /// [`CurveError::InvalidCoefficient`] for a negative or non-finite coefficient,
    /// [`CurveError::AllZero`] when none is positive (including an empty mix).
    pub fn mix(terms: impl IntoIterator<Item = (CurveShape, f32)>) -> Result<Curve, CurveError> {
        // f64 so that large finite coefficients cannot overflow the sum.
        let mut sums = [0.0f64; 4];
        for (shape, value) in terms {
            if !value.is_finite() || value < 0.0 {
                return Err(CurveError::InvalidCoefficient { shape, value });
            }
            sums[shape.index()] += f64::from(value);
        }
        let total: f64 = sums.iter().sum();
        if total <= 0.0 {
            return Err(CurveError::AllZero);
        }
        Ok(Curve { coefficients: sums.map(|c| (c / total) as f32) })
    }

    /// The normalised coefficient of `shape` (0 when the mix leaves it out).
    pub fn coefficient(&self, shape: CurveShape) -> f32 {
        self.coefficients[shape.index()]
    }

    /// The weight of ring k (1..=Nr) of a border node with Nr rings, in [0, 1]; k = 0
    /// gives 1 and k > Nr gives 0 (see [`linear`]).
    pub fn weight(&self, k: u32, nr: u32) -> f32 {
        self.mix_of(|shape| shape.eval(k, nr))
    }

    /// The weight at T_l = `t` in [0, 1] (see [`CurveShape::eval_at`]), in [0, 1].
    pub fn weight_at(&self, t: f32) -> f32 {
        self.mix_of(|shape| shape.eval_at(t))
    }

    fn mix_of(&self, eval: impl Fn(CurveShape) -> f32) -> f32 {
        let mut w = 0.0f32;
        for shape in CurveShape::ALL {
            let c = self.coefficient(shape);
            // Skipping absent shapes keeps a pure curve bit-identical to its function.
            if c > 0.0 {
                w += c * eval(shape);
            }
        }
        // Normalised coefficients can sum to 1 + ε.
        w.clamp(0.0, 1.0)
    }
}

impl Default for Curve {
    fn default() -> Self {
        Curve::pure(CurveShape::Sine)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::falloff::testing::close;

    #[test]
    fn transition_curves_eq5_nr5() {
        // T_l = (6 − k)/6; T_s = sin(T_l·π/2); T_c = 1 − cos(T_l·π/2); 3t² − 2t³ of T_l.
        // k=1: 5/6, sin 75° = 0.9659258, 1 − cos 75° = 0.7411810, 200/216 = 0.9259259
        // k=2: 4/6, sin 60° = 0.8660254, 1 − cos 60° = 0.5,       20/27   = 0.7407407
        // k=3: 3/6, sin 45° = 0.7071068, 1 − cos 45° = 0.2928932, 0.5
        // k=4: 2/6, sin 30° = 0.5,       1 − cos 30° = 0.1339746, 7/27    = 0.2592593
        // k=5: 1/6, sin 15° = 0.2588190, 1 − cos 15° = 0.0340742, 16/216  = 0.0740741
        let half_root2 = std::f32::consts::FRAC_1_SQRT_2;
        let table = [
            (1, 5.0 / 6.0, 0.965_926, 0.741_181, 200.0 / 216.0),
            (2, 4.0 / 6.0, 0.866_025_4, 0.5, 20.0 / 27.0),
            (3, 3.0 / 6.0, half_root2, 1.0 - half_root2, 0.5),
            (4, 2.0 / 6.0, 0.5, 0.133_974_6, 7.0 / 27.0),
            (5, 1.0 / 6.0, 0.258_819, 0.034_074_2, 16.0 / 216.0),
        ];
        for (k, tl, ts, tc, tss) in table {
            assert!(close(linear(k, 5), tl), "T_l({k})");
            assert!(close(sine(k, 5), ts), "T_s({k})");
            assert!(close(cosine(k, 5), tc), "T_c({k})");
            assert!(close(smoothstep(k, 5), tss), "smoothstep({k})");
        }
        for shape in CurveShape::ALL {
            assert_eq!(shape.eval(0, 5), 1.0, "{shape} at the selection");
            assert_eq!(shape.eval(6, 5), 0.0, "{shape} one past Nr");
            assert_eq!(shape.eval(60, 5), 0.0, "{shape} far past Nr");
        }
    }

    #[test]
    fn curves_at_a_continuous_t_agree_with_the_rings() {
        for shape in CurveShape::ALL {
            for nr in [1, 2, 5, 17] {
                for k in 0..=nr + 2 {
                    assert_eq!(shape.eval_at(linear(k, nr)).to_bits(), shape.eval(k, nr).to_bits(), "{shape} {k}/{nr}");
                }
            }
            // Out of range and NaN.
            assert_eq!(shape.eval_at(1.5), 1.0, "{shape}");
            assert_eq!(shape.eval_at(-0.5), 0.0, "{shape}");
            assert_eq!(shape.eval_at(f32::NAN), 0.0, "{shape}");
        }
        // sin(0.5·π/2) = sin 45°; {sine: 0.5, smoothstep: 0.5} at t = 0.5: 0.5·0.7071068 + 0.5·0.5.
        let mix = Curve::mix([(CurveShape::Sine, 1.0), (CurveShape::Smoothstep, 1.0)]).unwrap();
        assert!(close(mix.weight_at(0.5), 0.5 * std::f32::consts::FRAC_1_SQRT_2 + 0.25));
    }

    #[test]
    fn curve_mix_normalises() {
        // {linear: 0.25, sine: 0.75} at k=1, Nr=5: 0.25·5/6 + 0.75·0.9659258 = 0.9327777
        let mix = Curve::mix([(CurveShape::Linear, 0.25), (CurveShape::Sine, 0.75)]).unwrap();
        assert!(close(mix.weight(1, 5), 0.932_777_7));
        let scaled = Curve::mix([(CurveShape::Linear, 1.0), (CurveShape::Sine, 3.0)]).unwrap();
        assert!(close(scaled.coefficient(CurveShape::Linear), 0.25));
        assert!(close(scaled.coefficient(CurveShape::Sine), 0.75));
        assert_eq!(scaled.coefficient(CurveShape::Cosine), 0.0);
        let twice = Curve::mix([(CurveShape::Cosine, 1.0), (CurveShape::Cosine, 1.0)]).unwrap();
        assert_eq!(twice, Curve::pure(CurveShape::Cosine));
        assert_eq!(Curve::default().weight(3, 5), sine(3, 5));
        for k in 0..=7 {
            let w = mix.weight(k, 5);
            assert!((0.0..=1.0).contains(&w), "k={k}: {w}");
        }
    }

    #[test]
    fn curve_mix_rejects_bad_coefficients() {
        let bad = |v: f32| CurveError::InvalidCoefficient { shape: CurveShape::Sine, value: v };
        assert_eq!(Curve::mix([(CurveShape::Sine, -0.5)]), Err(bad(-0.5)));
        assert_eq!(Curve::mix([(CurveShape::Sine, f32::INFINITY)]), Err(bad(f32::INFINITY)));
        assert!(matches!(
            Curve::mix([(CurveShape::Linear, 1.0), (CurveShape::Sine, f32::NAN)]),
            Err(CurveError::InvalidCoefficient { shape: CurveShape::Sine, .. })
        ));
        assert_eq!(Curve::mix([(CurveShape::Linear, 0.0)]), Err(CurveError::AllZero));
        assert_eq!(Curve::mix([]), Err(CurveError::AllZero));
    }
}
