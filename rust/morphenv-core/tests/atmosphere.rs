//! The US Standard Atmosphere 1976 (`atmosphere::us76`) and gravity against the standard.
//!
//! Two kinds of reference:
//! - values of the standard's geometric-altitude tables (rounded to the digits printed there),
//!   checked to 0.1 % (density) or to the last printed digit (temperature, speed of sound,
//!   gravity);
//! - an independent evaluation of the standard's defining formulas that starts each layer from
//!   the standard's published layer-base values (its Table 4: `T_b`, `P_b`), whereas the crate
//!   derives the bases from sea level. Published `P_b` have 7 significant digits, so the two
//!   agree to ~1e-6; 1e-5 is asserted. The 71 km density used below, 7.19651e-5 kg/m^3, comes
//!   from this evaluation (layer 51-71 km geopotential, `H = r0 z / (r0 + z) = 70.2197` km,
//!   `T = 270.65 - 2.8 (H - 51) = 216.846` K, `P = 66.93887 (270.65 / T)^(g0 M0 / (R* L))
//!   = 4.4796` Pa, `rho = P M0 / (R* T)`); a value of 7.1966e-5 quoted for the table differs
//!   from it by 1.3e-5 relative, far inside the 0.1 % asserted.

use morphenv_core::atmosphere::{EARTH_RADIUS, G0, gravity, us76};
use morphenv_core::dynamics::{Plant, StageInputs};
use morphenv_core::scenario::paper_initial_state;

/// Published layer bases of US76 (Table 4): geopotential altitude m, lapse K/m, T_b K, P_b Pa.
const PUBLISHED_BASES: [(f64, f64, f64, f64); 7] = [
    (0.0, -0.0065, 288.15, 101_325.0),
    (11_000.0, 0.0, 216.65, 22_632.06),
    (20_000.0, 0.001, 216.65, 5_474.889),
    (32_000.0, 0.0028, 228.65, 868.0187),
    (47_000.0, 0.0, 270.65, 110.9063),
    (51_000.0, -0.0028, 270.65, 66.93887),
    (71_000.0, -0.002, 214.65, 3.956420),
];

/// The standard's constants, restated: r0 m, g0 m/s^2, R* J/(mol K), M0 kg/mol.
const R0: f64 = 6_356_766.0;
const STD_G0: f64 = 9.806_65;
const STD_R: f64 = 8.314_32;
const STD_M: f64 = 28.9644e-3;

/// `(T, p, rho, a)` at geometric altitude `z` by the standard's formulas from published bases.
fn reference(z: f64) -> (f64, f64, f64, f64) {
    let hg = R0 * z / (R0 + z);
    let &(hb, lapse, tb, pb) = PUBLISHED_BASES.iter().rev().find(|b| hg >= b.0).unwrap();
    let t = tb + lapse * (hg - hb);
    let k = STD_G0 * STD_M / STD_R;
    let p = if lapse == 0.0 {
        pb * (-k * (hg - hb) / tb).exp()
    } else {
        pb * (tb / t).powf(k / lapse)
    };
    (t, p, p * STD_M / (STD_R * t), (1.4 * STD_R * t / STD_M).sqrt())
}

#[test]
fn standard_constants_are_the_1976_values() {
    assert_eq!(EARTH_RADIUS, R0);
    assert_eq!(G0, STD_G0);
}

#[test]
fn density_matches_published_geometric_altitude_table() {
    // Geometric altitude km, density kg/m^3 (US76 geometric-altitude table).
    let table = [
        (0.0, 1.2250),
        (11.0, 3.6480e-1),
        (20.0, 8.8910e-2),
        (32.0, 1.3555e-2),
        (45.0, 1.9662e-3),
        (71.0, 7.19651e-5), // derived, see the module docs
    ];
    for (km, rho) in table {
        let got = us76(km * 1000.0).density;
        let rel = (got / rho - 1.0).abs();
        assert!(rel < 1e-3, "{km} km: density {got:e} vs table {rho:e} ({rel:e} relative)");
    }
}

#[test]
fn temperature_matches_published_geometric_altitude_table() {
    // Geometric altitude km, kinetic temperature K, printed to 1e-3 K.
    let table = [
        (0.0, 288.150),
        (11.0, 216.774),
        (20.0, 216.650),
        (32.0, 228.490),
        (45.0, 264.164),
        (71.0, 216.846),
    ];
    for (km, t) in table {
        let got = us76(km * 1000.0).temperature;
        assert!((got - t).abs() < 1e-3, "{km} km: temperature {got} vs table {t}");
    }
}

#[test]
fn temperature_at_layer_bases_is_the_standard_base_temperature() {
    for &(hb, _, tb, _) in &PUBLISHED_BASES {
        let z = R0 * hb / (R0 - hb); // geometric altitude of the geopotential base
        for dz in [-1e-3, 0.0, 1e-3] {
            let got = us76(z + dz).temperature;
            assert!((got - tb).abs() < 1e-4, "base {hb} m (z = {z:.3} m {dz:+}): T = {got} vs {tb}");
        }
    }
}

#[test]
fn paper_flight_condition_matches_the_vehicle_docs() {
    let a = us76(45_000.0);
    assert!((a.temperature - 264.164).abs() < 1e-3, "T = {}", a.temperature);
    assert!((a.pressure - 149.10).abs() < 0.01, "p = {}", a.pressure);
    assert!((a.density / 1.96628e-3 - 1.0).abs() < 1e-5, "rho = {}", a.density);
    assert!((a.speed_of_sound - 325.82).abs() < 0.01, "a = {}", a.speed_of_sound);
    let g = gravity(45_000.0);
    assert!((g - 9.6693).abs() < 1e-4, "g(45 km) = {g}");

    // What the plant reports at the paper's initial state: q = 10,837 Pa, Mach 10.19.
    let e = Plant::default().evaluate(
        &paper_initial_state(),
        &StageInputs {
            span: 1.0,
            span_rate: 0.0,
            disturbance: [0.0; 3],
        },
        [0.0; 3],
    );
    assert!((e.dynamic_pressure - 10_837.0).abs() < 1.0, "q = {}", e.dynamic_pressure);
    assert!((e.mach - 10.19).abs() < 0.005, "Mach = {}", e.mach);
}

#[test]
fn gravity_is_inverse_square_in_geometric_altitude() {
    assert_eq!(gravity(0.0), STD_G0);
    for km in [1.0, 11.0, 45.0, 71.0, 86.0] {
        let h = km * 1000.0;
        let expected = STD_G0 * (R0 / (R0 + h)).powi(2);
        assert!(
            (gravity(h) / expected - 1.0).abs() < 1e-14,
            "{km} km: g = {} vs {expected}",
            gravity(h)
        );
    }
}

#[test]
fn us76_matches_standard_formulas_from_published_layer_bases() {
    // Every 250 m from 0 to 86 km, plus the points just either side of each layer base.
    let mut heights: Vec<f64> = (0..=344).map(|i| i as f64 * 250.0).collect();
    for &(hb, ..) in &PUBLISHED_BASES[1..] {
        let z = R0 * hb / (R0 - hb);
        heights.extend([z - 0.5, z + 0.5]);
    }
    for z in heights {
        let (t, p, rho, a) = reference(z);
        let got = us76(z);
        let rel = |x: f64, y: f64| (x / y - 1.0).abs();
        assert!(rel(got.temperature, t) < 1e-12, "{z} m: T {} vs {t}", got.temperature);
        assert!(rel(got.pressure, p) < 1e-5, "{z} m: p {} vs {p}", got.pressure);
        assert!(rel(got.density, rho) < 1e-5, "{z} m: rho {} vs {rho}", got.density);
        assert!(rel(got.speed_of_sound, a) < 1e-12, "{z} m: a {} vs {a}", got.speed_of_sound);
    }
    let (.., rho71, _) = reference(71_000.0);
    assert!((rho71 / 7.19651e-5 - 1.0).abs() < 1e-5, "reference 71 km density {rho71:e}");
}
