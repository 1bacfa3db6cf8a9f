//! US Standard Atmosphere 1976, 0 to 86 km geometric altitude, and gravity with altitude
//! (`docs/model.md#8-atmosphere-and-gravity`).
//!
//! The seven layers are defined in geopotential altitude; base pressures are derived from
//! sea level by the standard's own hydrostatic formulas (not the rounded published values),
//! so the profile is continuous to rounding and an independent implementation of the same
//! formulas agrees bit-for-bit in practice.

/// Effective Earth radius of the standard, m.
pub const EARTH_RADIUS: f64 = 6_356_766.0;
/// Standard gravity at sea level, m/s^2.
pub const G0: f64 = 9.806_65;
/// Universal gas constant as the 1976 standard defines it, J/(kmol K) / 1000.
pub const R_STAR: f64 = 8.314_32;
/// Mean molar mass of air below 86 km, kg/mol.
pub const MOLAR_MASS: f64 = 28.9644e-3;
/// Ratio of specific heats of air.
pub const GAMMA_AIR: f64 = 1.4;
/// Highest geometric altitude the model covers, m; above it the 86 km values are returned.
pub const MAX_ALTITUDE: f64 = 86_000.0;
/// Lowest geometric altitude the model covers, m; below it the sea-level layer is extended.
pub const MIN_ALTITUDE: f64 = -5_000.0;

const SEA_LEVEL_TEMPERATURE: f64 = 288.15;
const SEA_LEVEL_PRESSURE: f64 = 101_325.0;
/// g0 M0 / R*, K/m.
const HYDROSTATIC: f64 = G0 * MOLAR_MASS / R_STAR;

/// Base geopotential altitude (m) and lapse rate (K/m) of each layer.
const LAYERS: [(f64, f64); 7] = [
    (0.0, -0.0065),
    (11_000.0, 0.0),
    (20_000.0, 0.001),
    (32_000.0, 0.0028),
    (47_000.0, 0.0),
    (51_000.0, -0.0028),
    (71_000.0, -0.002),
];

/// Base temperature and pressure of each layer, derived once from sea level.
struct LayerBases {
    temperature: [f64; 7],
    pressure: [f64; 7],
}

const fn layer_temperatures() -> [f64; 7] {
    let mut t = [SEA_LEVEL_TEMPERATURE; 7];
    let mut i = 1;
    while i < 7 {
        t[i] = t[i - 1] + LAYERS[i - 1].1 * (LAYERS[i].0 - LAYERS[i - 1].0);
        i += 1;
    }
    t
}

fn layer_bases() -> &'static LayerBases {
    static BASES: std::sync::OnceLock<LayerBases> = std::sync::OnceLock::new();
    BASES.get_or_init(|| {
        let temperature = layer_temperatures();
        let mut pressure = [SEA_LEVEL_PRESSURE; 7];
        for i in 1..7 {
            pressure[i] = layer_pressure(pressure[i - 1], temperature[i - 1], LAYERS[i - 1].1, LAYERS[i].0 - LAYERS[i - 1].0);
        }
        LayerBases { temperature, pressure }
    })
}

/// Pressure `dh` geopotential metres above a layer base of pressure `pb`, temperature `tb`, lapse `lapse`.
#[inline]
fn layer_pressure(pb: f64, tb: f64, lapse: f64, dh: f64) -> f64 {
    if lapse == 0.0 {
        pb * (-HYDROSTATIC * dh / tb).exp()
    } else {
        pb * (tb / (tb + lapse * dh)).powf(HYDROSTATIC / lapse)
    }
}

/// The state of the standard atmosphere at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtmosphereState {
    /// Kinetic temperature, K.
    pub temperature: f64,
    /// Static pressure, Pa.
    pub pressure: f64,
    /// Density, kg/m^3.
    pub density: f64,
    /// Speed of sound, m/s.
    pub speed_of_sound: f64,
    /// Geopotential altitude, m.
    pub geopotential: f64,
    /// Geometric altitude these values are for (the argument clamped to the model's range), m.
    pub altitude: f64,
    /// Index of the standard's layer (0 = troposphere).
    pub layer: usize,
}

/// Geopotential altitude (m) of a geometric altitude `h` (m).
#[inline]
pub fn geopotential(h: f64) -> f64 {
    EARTH_RADIUS * h / (EARTH_RADIUS + h)
}

/// US76 at geometric altitude `h` (m), clamped to [`MIN_ALTITUDE`], [`MAX_ALTITUDE`].
pub fn us76(h: f64) -> AtmosphereState {
    let bases = layer_bases();
    let altitude = h.clamp(MIN_ALTITUDE, MAX_ALTITUDE);
    let hg = geopotential(altitude);
    let layer = LAYERS.iter().rposition(|&(base, _)| hg >= base).unwrap_or(0);
    let (base, lapse) = LAYERS[layer];
    let tb = bases.temperature[layer];
    let temperature = tb + lapse * (hg - base);
    let pressure = layer_pressure(bases.pressure[layer], tb, lapse, hg - base);
    AtmosphereState {
        temperature,
        pressure,
        density: pressure * MOLAR_MASS / (R_STAR * temperature),
        speed_of_sound: speed_of_sound(temperature),
        geopotential: hg,
        altitude,
        layer,
    }
}

/// Farthest height change, m, that [`LocalAtmosphere::density`] covers by its series.
const EXPANSION_REACH: f64 = 100.0;
/// Farthest height change, m, at which [`LocalAtmosphere::at`] still serves a step's start: half
/// the reach, so the step's own stages stay inside it.
const START_REACH: f64 = 50.0;
/// Degree of the density series: the first omitted term is below 1e-18 relative over the reach.
const EXPANSION_DEGREE: usize = 7;

/// `c_j` of `rho / rho_b = sum c_j u^j` in each layer, `u = s dH` for a geopotential change `dH`
/// from the base: with a lapse rate `L`, `rho / rho_b = (1 + u)^-(k/L + 1)` with `s = L / T_b`
/// (binomial coefficients); isothermal, `exp(u)` with `s = -k / T_b`, `k = g0 M0 / R*`.
const fn expansion_coefficients() -> [[f64; EXPANSION_DEGREE + 1]; 7] {
    let mut out = [[0.0; EXPANSION_DEGREE + 1]; 7];
    let mut layer = 0;
    while layer < 7 {
        let lapse = LAYERS[layer].1;
        let mut c = 1.0;
        let mut j = 0;
        while j <= EXPANSION_DEGREE {
            out[layer][j] = c;
            let next = (j + 1) as f64;
            c = if lapse == 0.0 {
                c / next
            } else {
                -c * (HYDROSTATIC / lapse + next) / next
            };
            j += 1;
        }
        layer += 1;
    }
    out
}
const EXPANSION_COEFFICIENTS: [[f64; EXPANSION_DEGREE + 1]; 7] = expansion_coefficients();

/// Density, speed of sound and gravity at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Air {
    /// kg/m^3.
    pub density: f64,
    /// m/s.
    pub speed_of_sound: f64,
    /// m/s^2.
    pub gravity: f64,
}

impl Air {
    /// The full evaluation at geometric altitude `h` (m): [`us76`] and [`gravity`].
    pub fn at(h: f64) -> Self {
        Self::from_us76(&us76(h), h)
    }

    /// From [`us76`] at `h` (m) already evaluated.
    #[inline]
    pub fn from_us76(a: &AtmosphereState, h: f64) -> Self {
        Air {
            density: a.density,
            speed_of_sound: a.speed_of_sound,
            gravity: gravity(h),
        }
    }
}

/// The atmosphere near one base altitude, as short series in the geometric height change `dy`:
/// the RK4 stages need the density and gravity at three points within metres of a step's start,
/// and the closed loop those and the speed of sound at each step's start; `exp`/`powf` there
/// would cost most of a stage, and the divisions of the geopotential and the inverse square sat
/// on the stages' dependency chain. Built from [`us76`] at the base; within rounding of [`us76`]
/// and [`gravity`] (the same laws), falling back to them beyond [`EXPANSION_REACH`] or across a
/// layer boundary. Nothing accumulates: every value is one series step from a full evaluation
/// at the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalAtmosphere {
    altitude: f64,
    density: f64,
    temperature: f64,
    lapse: f64,
    /// Gravity at the base, m/s^2.
    gravity: f64,
    /// `1 / (R + h_b)`, 1/m: `x = dy / (R + h_b)` is the relative change of the radius.
    inv_radius: f64,
    /// `(R / (R + h_b))^2`: geopotential metres per geometric metre at the base.
    geopotential_rate: f64,
    /// `dy` range `[low, high)` that [`LocalAtmosphere::at`] serves: within [`START_REACH`],
    /// the layer and the model.
    start_range: (f64, f64),
    /// The same for [`LocalAtmosphere::near`], within [`EXPANSION_REACH`].
    stage_range: (f64, f64),
    /// `v = scale dy`, the series variable, 1/m.
    scale: f64,
    /// `rho / rho_b = sum a_j v^j`.
    coefficients: [f64; EXPANSION_DEGREE + 1],
}

impl LocalAtmosphere {
    pub fn new(base: &AtmosphereState) -> Self {
        let layer = base.layer;
        let (floor, lapse) = LAYERS[layer];
        let ceiling = if layer + 1 < LAYERS.len() {
            LAYERS[layer + 1].0
        } else {
            f64::INFINITY
        };
        let inv_radius = 1.0 / (EARTH_RADIUS + base.altitude);
        let r = EARTH_RADIUS * inv_radius;
        let geopotential_rate = r * r;
        // dH = r^2 dy / (1 + x) inverted: the geometric change that reaches a geopotential change.
        let geometric = |dhg: f64| dhg / (geopotential_rate - dhg * inv_radius);
        let floor_dy = geometric(floor - base.geopotential);
        let ceiling_dy = if ceiling.is_finite() {
            geometric(ceiling - base.geopotential)
        } else {
            f64::INFINITY
        };
        // The layer's floor is in it, its ceiling is not; the reach and the model's range are
        // inclusive at both ends.
        let range = |reach: f64| {
            let low = (-reach).max(floor_dy).max(MIN_ALTITUDE - base.altitude);
            let high = reach.next_up().min(ceiling_dy).min((MAX_ALTITUDE - base.altitude).next_up());
            (low, high)
        };
        // In `u = s dH` the US76 series is `sum c_j u^j`; with `v = s r^2 dy` and `x = kappa v`,
        // `u = v / (1 + kappa v)`, composed here once so that a stage needs no division.
        let s = if lapse == 0.0 {
            -HYDROSTATIC / base.temperature
        } else {
            lapse / base.temperature
        };
        let scale = s * geopotential_rate;
        let kappa = inv_radius / scale;
        let mut u = [0.0; EXPANSION_DEGREE + 1];
        let mut term = 1.0;
        for coefficient in u.iter_mut().skip(1) {
            *coefficient = term;
            term *= -kappa;
        }
        let c = &EXPANSION_COEFFICIENTS[layer];
        let mut coefficients = [0.0; EXPANSION_DEGREE + 1];
        coefficients[0] = c[EXPANSION_DEGREE];
        for j in (0..EXPANSION_DEGREE).rev() {
            coefficients = truncated_product(&coefficients, &u);
            coefficients[0] += c[j];
        }
        LocalAtmosphere {
            altitude: base.altitude,
            density: base.density,
            temperature: base.temperature,
            lapse,
            gravity: gravity(base.altitude),
            inv_radius,
            geopotential_rate,
            start_range: range(START_REACH),
            stage_range: range(EXPANSION_REACH),
            scale,
            coefficients,
        }
    }

    /// The local atmosphere based at geometric altitude `h` (m).
    pub fn at_altitude(h: f64) -> Self {
        Self::new(&us76(h))
    }

    #[inline(always)]
    fn density_ratio(&self, dy: f64) -> f64 {
        let v = self.scale * dy;
        // Estrin's scheme: the same terms as Horner's, in a third of the dependent steps.
        let c = &self.coefficients;
        let v2 = v * v;
        let v4 = v2 * v2;
        let low = v2.mul_add(c[3].mul_add(v, c[2]), c[1].mul_add(v, c[0]));
        let high = v2.mul_add(c[7].mul_add(v, c[6]), c[5].mul_add(v, c[4]));
        v4.mul_add(high, low)
    }

    /// `g / g_b = (1 + x)^-2`; the first omitted term, `5 x^4`, is below 3e-19 over the reach.
    #[inline(always)]
    fn gravity_at(&self, dy: f64) -> f64 {
        let x = self.inv_radius * dy;
        let x2 = x * x;
        self.gravity * x2.mul_add((-4.0f64).mul_add(x, 3.0), (-2.0f64).mul_add(x, 1.0))
    }

    /// The air at `h` (m) when it is within [`START_REACH`] of the base and in its layer;
    /// `None` means: build a new one at `h`.
    #[inline(always)]
    pub fn at(&self, h: f64) -> Option<Air> {
        let dy = h - self.altitude;
        let (low, high) = self.start_range;
        if !(low <= dy && dy < high) {
            return None;
        }
        // dH = r^2 dy / (1 + x), to the x^3 term (x^4 < 4e-21 here).
        let x = self.inv_radius * dy;
        let dhg = self.geopotential_rate * dy * ((1.0 - x) + x * x * (1.0 - x));
        Some(Air {
            density: self.density * self.density_ratio(dy),
            speed_of_sound: speed_of_sound(self.temperature + self.lapse * dhg),
            gravity: self.gravity_at(dy),
        })
    }

    /// `(density kg/m^3, gravity m/s^2)` at geometric altitude `h`.
    // Always inlined: the RK4 stages call it three times a step, and the call cost a tenth of it.
    #[inline(always)]
    pub fn near(&self, h: f64) -> (f64, f64) {
        let dy = h - self.altitude;
        let (low, high) = self.stage_range;
        if low <= dy && dy < high {
            (self.density * self.density_ratio(dy), self.gravity_at(dy))
        } else {
            (us76(h).density, gravity(h))
        }
    }
}

/// `a b` truncated to the series' degree.
fn truncated_product(a: &[f64; EXPANSION_DEGREE + 1], b: &[f64; EXPANSION_DEGREE + 1]) -> [f64; EXPANSION_DEGREE + 1] {
    let mut out = [0.0; EXPANSION_DEGREE + 1];
    for (i, ai) in a.iter().enumerate() {
        for (j, bj) in b.iter().enumerate().take(EXPANSION_DEGREE + 1 - i) {
            out[i + j] += ai * bj;
        }
    }
    out
}

/// Speed of sound at kinetic temperature `temperature` (K), m/s.
#[inline]
fn speed_of_sound(temperature: f64) -> f64 {
    (GAMMA_AIR * R_STAR * temperature / MOLAR_MASS).sqrt()
}

/// Gravity at geometric altitude `h` (m): inverse-square with the standard's Earth radius, m/s^2.
#[inline]
pub fn gravity(h: f64) -> f64 {
    let r = EARTH_RADIUS / (EARTH_RADIUS + h);
    G0 * r * r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sea_level_is_the_standard_day() {
        let a = us76(0.0);
        assert_eq!(a.temperature, 288.15);
        assert_eq!(a.pressure, 101_325.0);
        assert!((a.density - 1.2250).abs() < 1e-4);
        assert!((a.speed_of_sound - 340.294).abs() < 1e-3);
    }

    #[test]
    fn local_atmosphere_agrees_with_us76_and_gravity_to_rounding() {
        for base_h in [
            -4_990.0, 0.0, 5_000.0, 11_010.0, 25_000.0, 45_000.0, 48_000.0, 60_000.0, 80_000.0, 85_990.0,
        ] {
            let local = LocalAtmosphere::at_altitude(base_h);
            for dh in [
                -120.0, -100.0, -60.0, -50.0, -20.0, -1.0, -1e-3, 0.0, 1e-3, 0.5, 7.0, 30.0, 49.9, 60.0, 99.9, 120.0,
            ] {
                let full = us76(base_h + dh);
                let exact = full.density;
                let (near, near_gravity) = local.near(base_h + dh);
                assert!(
                    (near_gravity / gravity(base_h + dh) - 1.0).abs() < 4.0 * f64::EPSILON,
                    "{base_h} + {dh}"
                );
                if let Some(air) = local.at(base_h + dh) {
                    assert!(dh.abs() <= START_REACH);
                    assert_eq!((air.density, air.gravity), local.near(base_h + dh));
                    assert!(
                        (air.speed_of_sound / full.speed_of_sound - 1.0).abs() < 4.0 * f64::EPSILON,
                        "{base_h} + {dh}"
                    );
                }
                // us76 itself is good to about n ulps in a gradient layer (the rounding of the
                // temperature ratio is raised to n = g0 M0 / (R* L), up to 34), hence 64 eps.
                assert!(
                    (near / exact - 1.0).abs() < 64.0 * f64::EPSILON,
                    "{base_h} + {dh}: {near} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn local_atmosphere_hands_back_across_a_layer_boundary_or_beyond_its_reach() {
        let local = LocalAtmosphere::at_altitude(11_010.0); // 10 991 m geopotential, troposphere
        assert!(local.at(11_015.0).is_some());
        assert!(local.at(11_030.0).is_none(), "crosses the tropopause at 11 000 m geopotential");
        let local = LocalAtmosphere::at_altitude(30_000.0);
        assert!(local.at(30_000.0 + START_REACH).is_some() && local.at(30_000.0 - START_REACH - 0.1).is_none());
        assert!(LocalAtmosphere::at_altitude(MAX_ALTITUDE).at(MAX_ALTITUDE + 1.0).is_none());
    }

    #[test]
    fn profile_is_continuous_at_layer_bases() {
        for &(base, _) in &LAYERS[1..] {
            let h = EARTH_RADIUS * base / (EARTH_RADIUS - base); // geometric altitude of the base
            let below = us76(h - 1e-6);
            let above = us76(h + 1e-6);
            assert!((below.pressure / above.pressure - 1.0).abs() < 1e-9, "pressure jumps at {base}");
            assert!((below.temperature - above.temperature).abs() < 1e-6, "temperature jumps at {base}");
        }
    }
}
