//! The vehicle: mass, geometry, inertia and aerodynamic coefficients as functions of the span ratio.
//!
//! The default, [`Vehicle::paper_surrogate`], is **our assumption, not the paper's data**: the paper
//! gives no mass, inertia or aerodynamics, so this surrogate is calibrated to what the paper's own
//! gains imply (`docs/vehicle.md#why-these-numbers`): `phi_hat(1) ~ T/J` fixes the inertias, Table 4's
//! `phi_c(1)` fixes the control power, and the paper's TEC fixes the trim moments.

use crate::schema::Valid;

/// Aerodynamic force and moment coefficients at one flight condition.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AeroCoefficients {
    /// Axial force coefficient (positive backwards along -x1).
    pub axial: f64,
    /// Normal force coefficient (along +y1).
    pub normal: f64,
    /// Lateral force coefficient (along +z1).
    pub lateral: f64,
    /// Rolling moment coefficient `C_l` (about x1).
    pub roll: f64,
    /// Yawing moment coefficient `C_n` (about y1).
    pub yaw: f64,
    /// Pitching moment coefficient `C_m` (about z1).
    pub pitch: f64,
}

/// The part of a [`Vehicle`]'s model that depends on the span ratio alone: the RK4 stages and the
/// moment sensor share it, and while the span is held (most of a paper run) it is computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpanTerms {
    /// Span ratio `xi` these are for.
    pub span: f64,
    /// Morphing fraction `e = (xi - 1) / (span_max - 1)`.
    pub e: f64,
    /// `cn_alpha (1 + cn_alpha_e e)`.
    pub normal_slope: f64,
    /// `cl_beta + cl_beta_e e`.
    pub roll_beta: f64,
    /// `cl_p xi^2`.
    pub roll_damping: f64,
    /// `cn_beta + cn_beta_e e`.
    pub yaw_beta: f64,
    /// `cm_alpha + cm_alpha_e e`.
    pub pitch_alpha: f64,
    /// `cm_q (1 + cm_q_e e)`.
    pub pitch_damping: f64,
    /// `cm_e e`.
    pub pitch_trim: f64,
    /// Principal inertias, kg m^2.
    pub inertia: [f64; 3],
}

/// Finite values of either sign (a coefficient).
const FINITE: Valid = Valid::open(f64::NEG_INFINITY, f64::INFINITY);

crate::config_struct! {
    /// Mass, geometry and the coefficient model of a span-morphing vehicle. `Default` is the
    /// `paper-surrogate` of `docs/vehicle.md#numbers`: our calibration, not the paper's data.
    ///
    /// Coefficients are polynomials in `alpha`, `beta` (rad), the morphing fraction
    /// `e = (xi - 1) / (span_max - 1)` and the non-dimensional body rates `w L / (2 V)`; control
    /// derivatives are per radian of rudder deflection and negative (positive deflection gives
    /// negative moment).
    #[derive(Debug, Clone, PartialEq)]
    pub struct Vehicle: "vehicle" {
        /// Mass (constant).
        mass: f64 = 1000.0; "kg"; Valid::positive(),
        /// Reference area `S`.
        reference_area: f64 = 6.0; "m^2"; Valid::positive(),
        /// Reference length `L` of all three moments.
        reference_length: f64 = 3.0; "m"; Valid::positive(),
        /// `J_x = jx0 + jx_span2 xi^2` (50 to 75 kg m^2 over the span range).
        jx0: f64 = 30.0; "kg m^2"; Valid::positive(),
        /// The `xi^2` term of `J_x`.
        jx_span2: f64 = 20.0; "kg m^2"; Valid::at_least(0.0),
        /// `J_y = jy0 + jy_span2 xi^2`.
        jy0: f64 = 1030.0; "kg m^2"; Valid::positive(),
        /// The `xi^2` term of `J_y`.
        jy_span2: f64 = 20.0; "kg m^2"; Valid::at_least(0.0),
        /// `J_z = jz0 + jz_span2 xi^2` (the outer wing moves along z1, so no `xi^2` term).
        jz0: f64 = 1000.0; "kg m^2"; Valid::positive(),
        /// The `xi^2` term of `J_z`.
        jz_span2: f64 = 0.0; "kg m^2"; Valid::at_least(0.0),
        /// Span ratio of the fully extended state (State II).
        span_max: f64 = 1.5; "1"; Valid::open(1.0, f64::INFINITY),
        /// `C_A = ca0 + ca_alpha2 alpha^2 + ca_e e`: the axial force coefficient at zero `alpha`.
        ca0: f64 = 0.035; "1"; FINITE,
        /// `C_A` per rad^2 of `alpha`.
        ca_alpha2: f64 = 0.15; "1/rad^2"; FINITE,
        /// `C_A` per unit of `e`.
        ca_e: f64 = 0.01; "1"; FINITE,
        /// `C_N = cn_alpha (1 + cn_alpha_e e) alpha`: the normal force slope.
        cn_alpha: f64 = 1.2; "1/rad"; FINITE,
        /// Relative change of `cn_alpha` per unit of `e`.
        cn_alpha_e: f64 = 0.2; "1"; FINITE,
        /// `C_Z = cz_beta beta`: the lateral force slope.
        cz_beta: f64 = -0.6; "1/rad"; FINITE,
        /// `C_m = cm_e e + (cm_alpha + cm_alpha_e e) alpha + cm_q (1 + cm_q_e e) w_z L/(2V) +
        /// cm_delta delta_z`: the pitching moment of morphing itself, per unit of `e`.
        cm_e: f64 = -0.0006; "1"; FINITE,
        /// `C_m` per rad of `alpha`.
        cm_alpha: f64 = -0.013; "1/rad"; FINITE,
        /// `C_m` per rad of `alpha` and unit of `e`.
        cm_alpha_e: f64 = 0.002; "1/rad"; FINITE,
        /// `C_m` per unit of the non-dimensional pitch rate (pitch damping).
        cm_q: f64 = -0.3; "1"; FINITE,
        /// Relative change of `cm_q` per unit of `e`.
        cm_q_e: f64 = 0.3; "1"; FINITE,
        /// `C_m` per rad of `delta_z` (negative: a positive deflection gives a negative moment).
        cm_delta: f64 = -0.0159; "1/rad"; FINITE,
        /// `C_n = (cn_beta + cn_beta_e e) beta + cn_r w_y L/(2V) + cn_delta delta_y`: `C_n` per
        /// rad of `beta`.
        cn_beta: f64 = -0.0020; "1/rad"; FINITE,
        /// `C_n` per rad of `beta` and unit of `e`.
        cn_beta_e: f64 = -0.0006; "1/rad"; FINITE,
        /// `C_n` per unit of the non-dimensional yaw rate (yaw damping).
        cn_r: f64 = -0.3; "1"; FINITE,
        /// `C_n` per rad of `delta_y` (negative).
        cn_delta: f64 = -0.00487; "1/rad"; FINITE,
        /// `C_l = (cl_beta + cl_beta_e e) beta + cl_p xi^2 w_x L/(2V) + cl_delta delta_x`: `C_l`
        /// per rad of `beta`.
        cl_beta: f64 = -0.0010; "1/rad"; FINITE,
        /// `C_l` per rad of `beta` and unit of `e`.
        cl_beta_e: f64 = -0.0005; "1/rad"; FINITE,
        /// `C_l` per unit of `xi^2` times the non-dimensional roll rate (roll damping).
        cl_p: f64 = -0.05; "1"; FINITE,
        /// `C_l` per rad of `delta_x` (negative).
        cl_delta: f64 = -0.0041; "1/rad"; FINITE,
    }
}

/// The range of every [`VehicleScale`] factor.
const SCALE: Valid = Valid::left_open(0.0, 10.0);

crate::config_struct! {
    /// Multiplicative uncertainty on a [`Vehicle`]: one factor per named quantity, 1 the nominal
    /// value. [`VehicleScale::apply`] scales the nominal vehicle's fields, never a scaled one, so
    /// scales never compound; at 1 every field is unchanged bit for bit.
    #[allow(non_snake_case)]
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct VehicleScale: "vehicle_scale" {
        /// Mass `m`.
        mass: f64 = 1.0; "1"; SCALE,
        /// The whole roll inertia `J_x` (`jx0` and `jx_span2`).
        inertia_x: f64 = 1.0; "1"; SCALE,
        /// The whole yaw inertia `J_y` (`jy0` and `jy_span2`).
        inertia_y: f64 = 1.0; "1"; SCALE,
        /// The whole pitch inertia `J_z` (`jz0` and `jz_span2`).
        inertia_z: f64 = 1.0; "1"; SCALE,
        /// The axial force coefficient `C_A` (`ca0`, `ca_alpha2`, `ca_e`).
        C_A: f64 = 1.0; "1"; SCALE,
        /// The normal force coefficient `C_N` (`cn_alpha`).
        C_N: f64 = 1.0; "1"; SCALE,
        /// The lateral force coefficient `C_Z` (`cz_beta`).
        C_Z: f64 = 1.0; "1"; SCALE,
        /// The pitching moment `C_m` except its deflection term (`cm_e`, `cm_alpha`, `cm_alpha_e`, `cm_q`).
        C_m: f64 = 1.0; "1"; SCALE,
        /// The yawing moment `C_n` except its deflection term (`cn_beta`, `cn_beta_e`, `cn_r`).
        C_n: f64 = 1.0; "1"; SCALE,
        /// The rolling moment `C_l` except its deflection term (`cl_beta`, `cl_beta_e`, `cl_p`).
        C_l: f64 = 1.0; "1"; SCALE,
        /// Pitch control effectiveness `cm_delta`.
        C_m_delta: f64 = 1.0; "1"; SCALE,
        /// Yaw control effectiveness `cn_delta`.
        C_n_delta: f64 = 1.0; "1"; SCALE,
        /// Roll control effectiveness `cl_delta`.
        C_l_delta: f64 = 1.0; "1"; SCALE,
    }
}

impl VehicleScale {
    /// `nominal` with every field multiplied by its quantity's factor.
    pub fn apply(&self, nominal: &Vehicle) -> Vehicle {
        let v = nominal;
        Vehicle {
            mass: v.mass * self.mass,
            jx0: v.jx0 * self.inertia_x,
            jx_span2: v.jx_span2 * self.inertia_x,
            jy0: v.jy0 * self.inertia_y,
            jy_span2: v.jy_span2 * self.inertia_y,
            jz0: v.jz0 * self.inertia_z,
            jz_span2: v.jz_span2 * self.inertia_z,
            ca0: v.ca0 * self.C_A,
            ca_alpha2: v.ca_alpha2 * self.C_A,
            ca_e: v.ca_e * self.C_A,
            cn_alpha: v.cn_alpha * self.C_N,
            cz_beta: v.cz_beta * self.C_Z,
            cm_e: v.cm_e * self.C_m,
            cm_alpha: v.cm_alpha * self.C_m,
            cm_alpha_e: v.cm_alpha_e * self.C_m,
            cm_q: v.cm_q * self.C_m,
            cm_delta: v.cm_delta * self.C_m_delta,
            cn_beta: v.cn_beta * self.C_n,
            cn_beta_e: v.cn_beta_e * self.C_n,
            cn_r: v.cn_r * self.C_n,
            cn_delta: v.cn_delta * self.C_n_delta,
            cl_beta: v.cl_beta * self.C_l,
            cl_beta_e: v.cl_beta_e * self.C_l,
            cl_p: v.cl_p * self.C_l,
            cl_delta: v.cl_delta * self.C_l_delta,
            ..v.clone()
        }
    }
}

impl Vehicle {
    /// The `paper-surrogate` vehicle of `docs/vehicle.md#numbers` (calibrated, not the paper's
    /// data): the defaults declared above.
    pub fn paper_surrogate() -> Self {
        Self::default()
    }

    /// Names accepted by [`Vehicle::by_name`].
    pub const NAMES: [&'static str; 1] = ["paper-surrogate"];

    /// The vehicle named `paper-surrogate`; any other name is refused, listing [`Vehicle::NAMES`].
    pub fn by_name(name: &str) -> crate::Result<Self> {
        match name {
            "paper-surrogate" => Ok(Self::paper_surrogate()),
            other => Err(crate::Error::unknown("vehicle", other, &Self::NAMES)),
        }
    }

    /// Principal inertias `(J_x, J_y, J_z)` at span ratio `xi`, kg m^2 (`docs/model.md` (6.2)).
    #[inline]
    pub fn inertia(&self, xi: f64) -> [f64; 3] {
        let xi2 = xi * xi;
        [
            self.jx0 + self.jx_span2 * xi2,
            self.jy0 + self.jy_span2 * xi2,
            self.jz0 + self.jz_span2 * xi2,
        ]
    }

    /// Time derivative of the principal inertias given `d xi / dt`, kg m^2/s (`docs/model.md` (6.3)).
    #[inline]
    pub fn inertia_rate(&self, xi: f64, span_rate: f64) -> [f64; 3] {
        let d = 2.0 * xi * span_rate;
        [self.jx_span2 * d, self.jy_span2 * d, self.jz_span2 * d]
    }

    /// Moment per radian of rudder deflection, `(dM_x, dM_y, dM_z) / d delta`, at dynamic pressure `q`
    /// (`docs/model.md` (7.9)).
    #[inline]
    pub fn control_power(&self, q: f64) -> [f64; 3] {
        let qsl = q * self.reference_area * self.reference_length;
        [self.cl_delta * qsl, self.cn_delta * qsl, self.cm_delta * qsl]
    }

    /// Coefficients at angle of attack `alpha`, sideslip `beta` (rad), body rates `omega` (rad/s),
    /// airspeed `speed` (m/s), span ratio `xi` and deflections `delta` (rad, x/y/z channels).
    #[inline(always)]
    pub fn coefficients(&self, alpha: f64, beta: f64, omega: [f64; 3], speed: f64, xi: f64, delta: [f64; 3]) -> AeroCoefficients {
        self.coefficients_at_rate_scale(alpha, beta, omega, self.reference_length / (2.0 * speed), xi, delta)
    }

    /// [`Vehicle::coefficients`] given `rate_scale = L / (2 V)`, s, which turns body rates into
    /// the non-dimensional `w L / (2 V)`.
    #[inline(always)]
    pub fn coefficients_at_rate_scale(
        &self,
        alpha: f64,
        beta: f64,
        omega: [f64; 3],
        rate_scale: f64,
        xi: f64,
        delta: [f64; 3],
    ) -> AeroCoefficients {
        self.coefficients_with(&self.span_terms(xi), alpha, beta, omega, rate_scale, delta)
    }

    /// What of the model depends on the span ratio `xi` alone, for [`Vehicle::coefficients_with`].
    #[inline(always)]
    pub fn span_terms(&self, xi: f64) -> SpanTerms {
        let e = (xi - 1.0) / (self.span_max - 1.0);
        SpanTerms {
            span: xi,
            e,
            normal_slope: self.cn_alpha * self.cn_alpha_e.mul_add(e, 1.0),
            roll_beta: self.cl_beta_e.mul_add(e, self.cl_beta),
            roll_damping: self.cl_p * xi * xi,
            yaw_beta: self.cn_beta_e.mul_add(e, self.cn_beta),
            pitch_alpha: self.cm_alpha_e.mul_add(e, self.cm_alpha),
            pitch_damping: self.cm_q * self.cm_q_e.mul_add(e, 1.0),
            pitch_trim: self.cm_e * e,
            inertia: self.inertia(xi),
        }
    }

    /// [`Vehicle::coefficients_at_rate_scale`] with the span ratio's terms given: the same values,
    /// bit for bit. The model is `docs/model.md` (7.2)-(7.7).
    #[inline(always)]
    pub fn coefficients_with(
        &self,
        span: &SpanTerms,
        alpha: f64,
        beta: f64,
        omega: [f64; 3],
        rate_scale: f64,
        delta: [f64; 3],
    ) -> AeroCoefficients {
        let [p, r, q] = [omega[0] * rate_scale, omega[1] * rate_scale, omega[2] * rate_scale];
        AeroCoefficients {
            axial: self.ca_e.mul_add(span.e, (self.ca_alpha2 * alpha).mul_add(alpha, self.ca0)),
            normal: span.normal_slope * alpha,
            lateral: self.cz_beta * beta,
            roll: self.cl_delta.mul_add(delta[0], span.roll_beta.mul_add(beta, span.roll_damping * p)),
            yaw: self.cn_delta.mul_add(delta[1], span.yaw_beta.mul_add(beta, self.cn_r * r)),
            pitch: self.cm_delta.mul_add(
                delta[2],
                span.pitch_alpha.mul_add(alpha, span.pitch_damping.mul_add(q, span.pitch_trim)),
            ),
        }
    }
}

#[cfg(test)]
mod scale_tests {
    use super::*;
    use crate::schema::{Configurable, Value};

    /// The fields of the nominal vehicle each scale must multiply, and no other.
    const TERMS: [(&str, &[&str]); 13] = [
        ("mass", &["mass"]),
        ("inertia_x", &["jx0", "jx_span2"]),
        ("inertia_y", &["jy0", "jy_span2"]),
        ("inertia_z", &["jz0", "jz_span2"]),
        ("C_A", &["ca0", "ca_alpha2", "ca_e"]),
        ("C_N", &["cn_alpha"]),
        ("C_Z", &["cz_beta"]),
        ("C_m", &["cm_e", "cm_alpha", "cm_alpha_e", "cm_q"]),
        ("C_n", &["cn_beta", "cn_beta_e", "cn_r"]),
        ("C_l", &["cl_beta", "cl_beta_e", "cl_p"]),
        ("C_m_delta", &["cm_delta"]),
        ("C_n_delta", &["cn_delta"]),
        ("C_l_delta", &["cl_delta"]),
    ];

    fn float(v: &Vehicle, name: &str) -> f64 {
        match v.get(name).unwrap() {
            Value::Float(x) => x,
            other => panic!("{name}: {other:?}"),
        }
    }

    #[test]
    fn nominal_scales_leave_the_vehicle_unchanged_bit_for_bit() {
        let nominal = Vehicle::paper_surrogate();
        assert_eq!(VehicleScale::default().apply(&nominal), nominal);
    }

    #[test]
    fn each_scale_multiplies_exactly_the_terms_it_names() {
        let nominal = Vehicle::paper_surrogate();
        assert_eq!(TERMS.len(), VehicleScale::FIELDS.len());
        for (scale, terms) in TERMS {
            let mut s = VehicleScale::default();
            s.set(scale, &Value::Float(1.5)).unwrap();
            let scaled = s.apply(&nominal);
            for field in Vehicle::FIELDS {
                let (before, after) = (float(&nominal, field.name), float(&scaled, field.name));
                if terms.contains(&field.name) {
                    assert_eq!(after, before * 1.5, "{scale} scales {}", field.name);
                } else {
                    assert_eq!(after.to_bits(), before.to_bits(), "{scale} leaves {} alone", field.name);
                }
            }
        }
    }

    #[test]
    fn a_scale_out_of_range_is_refused_naming_it() {
        let mut s = VehicleScale::default();
        for bad in [0.0, -1.0, 11.0, f64::NAN] {
            let err = s.set("C_m_delta", &Value::Float(bad)).unwrap_err();
            assert!(err.to_string().starts_with("C_m_delta"), "{err}");
        }
        assert_eq!(s, VehicleScale::default());
    }
}
