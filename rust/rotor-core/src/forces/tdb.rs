//! Touchdown-bearing (TDB) contact force: paper §2.3, Eqs. 9–16, parameters paper Table 1
//! (docs/dynamics.md, "Touchdown bearings").
//! Pure functions, SI units, no allocation, no panics.
//!
//! Geometry (global x, y of [`crate::fe::dofs`], spin ω about +z):
//! * r = |(x, y)| is the rotor centre relative to the bearing centre, n = (x, y)/r the outward
//!   normal and t = (−n_y, n_x) = j e^{jφ} the tangent (direction of increasing φ).
//! * Penetration r_e = r − c (Eq. 9); penetration rate ṙ_e = n·v = (x ẋ + y ẏ)/r.
//! * Sliding velocity v_r = (x ẏ − y ẋ)/r + ω R (Eq. 14): velocity of the rotor surface at the
//!   contact point along t, relative to the non-rotating TDB race.
//!
//! Normal force for r_e > 0 (zero otherwise), with s = f(r_e) the switch of Eq. 11:
//! * support, Eq. 10: F_s = s (k_t r_e + c_t ṙ_e);
//! * contact, Eq. 12: F_c = s (k_c r_e^p + b r_e^p ṙ_e^q), b = 1.5 λ k_c (Hunt–Crossley).
//!   The paper prints the damping term as `b f(r_e^p) ṙ_e^q`. Read literally (switch of r_e^p,
//!   ≈ 1 in contact) it is a constant damper b = 1.5·0.08·2.02e9 ≈ 2.4e8 N s/m: kilonewtons at
//!   mm/s, i.e. a dead (fully plastic) contact. Hunt & Crossley (1975, J. Appl. Mech. 42) scale
//!   the damping with the penetration, F = k δ^p + b δ^p δ̇, which vanishes at first touch and
//!   gives a restitution e ≈ 1 − λ v₀. We read the print as s · b r_e^p ṙ_e^q; ṙ_e^q means
//!   sign(ṙ_e)|ṙ_e|^q (exactly ṙ_e for q = 1).
//! * No adhesion: F_s and F_c are each clamped at ≥ 0 (their damping terms would otherwise pull
//!   the rotor back while it separates).
//! * F_s and F_c act in parallel and are summed, as in the paper's Eq. 16
//!   (−L_t (f_ns + f_nc + f_tc)).
//!
//! Onset: s(0⁺) = 0.5 and s → 1 within a few 1/(π γ_k) (≈ 3 pm for γ_k = 1e11). The elastic
//! parts vanish with r_e, so the static force is continuous at first touch; the support damping
//! c_t ṙ_e is not (paper's law): it jumps to ½ c_t ṙ_e at r_e = 0⁺ and to ≈ c_t ṙ_e picometres
//! later. The Hunt–Crossley part is continuous.
//!
//! Friction, Eq. 13: f_tc = j μ(v_r) f_nc acts on the contact normal force only. The force on the
//! rotor is f = −(F_s + F_c) n − μ(v_r) F_c t: it pushes the rotor out of the race and, μ being
//! odd, opposes the slip v_r.
//!
//! **Rolling-element TDB** (issue 20, item 2; [`rolling_tdb_force`]): the journal touches the
//! inner race of a ball bearing, which turns about the bearing axis at ω_race. The normal force
//! is the same; the friction is driven by the journal–race slip v_r = v_t + (Ω − ω_race) R
//! instead of v_t + Ω R, and its reaction R μ(v_r) F_c spins the race up against the bearing's
//! own friction (model and defaults: [`crate::model::RollingElement`]). The race equation
//! I_race ω̇ = R μ(v_r) F_c − (T₀ + μ_b F_n R) tanh(ω/ω_ε) − c_v ω is stiff once the race
//! catches up with the journal (the friction slope R² F_c μ′ ≈ 1e3 N m s at 10 kN gives a time
//! constant of ~10 µs or less for I_race = 0.01 kg m²), so it is integrated implicitly with
//! the end-of-step contact force: backward Euler, solved per force evaluation
//! ([`race_speed_after`]), so the Newton iteration of the step sees the race speed as a
//! function of the journal's own position and velocity (the forces stay block-diagonal).
//!
//! **Torque on the spin.** The friction force F_t (along t) acts at the contact point R n of the
//! journal: torque R n × F_t t = R F_t about +z ([`TdbForce::spin_torque`]).

use crate::model::{RollingElement, Tdb};

/// Force of one TDB on the rotor at its node, and diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TdbForce {
    /// N, force ON THE ROTOR along global x.
    pub fx: f64,
    /// N, force ON THE ROTOR along global y.
    pub fy: f64,
    /// N, total normal force magnitude (≥ 0), support + contact.
    pub normal: f64,
    /// N, Hertz + Hunt–Crossley part (≥ 0); the friction acts on this part.
    pub contact_normal: f64,
    /// N, tangential friction force, signed along the tangent t = (−n_y, n_x).
    pub friction: f64,
    /// m, r_e = |r| − c (negative = clearance left).
    pub penetration: f64,
    /// m/s, sliding velocity v_r (journal surface relative to the race).
    pub sliding_velocity: f64,
}

impl TdbForce {
    /// Torque of the friction on the rotor spin about +z (N m): R F_t, R the journal radius.
    #[inline]
    pub fn spin_torque(&self, p: &Tdb) -> f64 {
        p.radius * self.friction
    }

    /// Power dissipated by the sliding friction (W, ≥ 0): −F_t v_r.
    #[inline]
    pub fn slip_power(&self) -> f64 {
        -self.friction * self.sliding_velocity
    }
}

/// Ratio v_g / v_t of [`friction_coefficient`]: tanh(v / v_t) is within 0.07 % of 1 at |v| = v_g.
const TANH_VELOCITY_RATIO: f64 = 4.0;
/// Ratio v_s / v_g of [`friction_coefficient`]: Stribeck decay from μ_s to μ_d over a few v_g.
const STRIBECK_VELOCITY_RATIO: f64 = 4.0;

/// Switch f(r_e) = arctan(π γ_k r_e)/π + 0.5 (paper Eq. 11; γ_k in 1/m, r_e in m). Rises from 0 to
/// 1 over a width ~1/(π γ_k) around r_e = 0, with f(0) = 0.5.
#[inline]
pub fn switch(gamma_k: f64, r_e: f64) -> f64 {
    (std::f64::consts::PI * gamma_k * r_e).atan() / std::f64::consts::PI + 0.5
}

/// Regularised, bounded friction coefficient μ(v_r), odd in v_r (v_r in m/s).
///
/// The printed Eq. 15 is not bounded by μ_s (peak ≈ 300 for v_g = 0.01 m/s), so we
/// use the regularised Stribeck law of Andersson, Söderberg & Björklund (2007, "Friction models
/// for sliding dry, boundary and mixed lubricated contacts", Tribology International 40):
///
/// μ(v) = [μ_d + (μ_s − μ_d) exp(−(v/v_s)²)] tanh(v/v_t),  v_t = v_g/4,  v_s = 4 v_g.
///
/// Odd (tanh odd, the bracket even). Bounded: |tanh| < 1 and the bracket lies between μ_d and
/// μ_s, so |μ| < max(μ_s, μ_d). For Table 1 (μ_d = 0.1, μ_s = 0.2) the peak is 0.1956 = 0.978 μ_s
/// at |v| ≈ 0.73 v_g; for |v| ≫ v_g, μ → μ_d (|μ − μ_d| < 1e-200 at 100 v_g). v_g is
/// `p.friction_velocity` (its sign is ignored; v_g = 0 gives Coulomb friction μ_d sign(v)).
#[inline]
pub fn friction_coefficient(p: &Tdb, sliding_velocity: f64) -> f64 {
    let v = sliding_velocity;
    if v == 0.0 {
        return 0.0; // odd function; also avoids 0/0 when v_g = 0
    }
    let v_g = p.friction_velocity.abs();
    let v_t = v_g / TANH_VELOCITY_RATIO;
    let v_s = v_g * STRIBECK_VELOCITY_RATIO;
    let (mu_s, mu_d) = (p.friction_static, p.friction_dynamic);
    let u = v / v_s;
    // exp(−u²) is exactly 0 in f64 beyond u² ≈ 745; skipping it there saves libm's slow
    // underflow path without changing a bit.
    let stribeck = if u * u > 750.0 { 0.0 } else { (-u * u).exp() };
    (mu_d + (mu_s - mu_d) * stribeck) * (v / v_t).tanh()
}

/// Force of the TDB `p` on the rotor (see the module docs for the law and its sources).
///
/// x, y: rotor centre at the TDB node relative to the bearing centre (m); vx, vy: its velocity
/// (m/s); spin: rotor spin speed (rad/s, about +z). At r = 0 (normal undefined, never in contact
/// for c > 0) the force is zero and v_r = ω R. Finite input gives finite output (unless the force
/// overflows f64); non-finite input does not panic: a NaN position gives zero force with a NaN
/// `penetration`, an infinite one may give NaN fields.
pub fn tdb_force(p: &Tdb, x: f64, y: f64, vx: f64, vy: f64, spin: f64) -> TdbForce {
    let normal = normal_force(p, x, y, vx, vy);
    with_friction(p, normal, spin * p.radius)
}

/// Geometry and normal force of a contact, before friction: (force with `fx`, `fy` = the normal
/// part and `sliding_velocity` = v_t, the tangential velocity of the journal centre), and the
/// normal direction (n_x, n_y) (0, 0 at r = 0).
#[derive(Debug, Clone, Copy)]
pub struct NormalContact {
    out: TdbForce,
    n: (f64, f64),
    in_contact: bool,
}

impl NormalContact {
    /// Contact (Hertz + Hunt–Crossley) part of the normal force (N).
    pub fn contact_normal(&self) -> f64 {
        self.out.contact_normal
    }
    /// Total normal force (N).
    pub fn normal(&self) -> f64 {
        self.out.normal
    }
    /// Tangential velocity of the journal centre v_t (m/s).
    pub fn tangential_velocity(&self) -> f64 {
        self.out.sliding_velocity
    }
}

/// The normal part of [`tdb_force`] (see the module docs).
pub fn normal_force(p: &Tdb, x: f64, y: f64, vx: f64, vy: f64) -> NormalContact {
    let r = x.hypot(y);
    if r == 0.0 {
        return NormalContact { out: TdbForce { penetration: -p.clearance, ..TdbForce::default() }, n: (0.0, 0.0), in_contact: false };
    }
    let (nx, ny) = (x / r, y / r);
    let r_e = r - p.clearance;
    let rdot = nx * vx + ny * vy;
    let v_t = nx * vy - ny * vx;
    let mut out = TdbForce { penetration: r_e, sliding_velocity: v_t, ..TdbForce::default() };
    // A NaN penetration gives no contact force; the NaN `penetration` field reports it.
    if r_e.is_nan() || r_e <= 0.0 {
        return NormalContact { out, n: (nx, ny), in_contact: false };
    }
    let s = switch(p.switch_sharpness, r_e);
    let support = (s * (p.support_stiffness * r_e + p.support_damping * rdot)).max(0.0);
    let rate_q = if p.damping_exponent == 1.0 {
        rdot
    } else {
        rdot.abs().powf(p.damping_exponent).copysign(rdot)
    };
    let b = 1.5 * p.contact_parameter * p.contact_stiffness;
    // s r_e^p (k_c + b ṙ_e^q), factored so that an overflowing r_e^p with ṙ_e = 0 stays inf, not NaN.
    let contact = (s * r_e.powf(p.contact_exponent) * (p.contact_stiffness + b * rate_q)).max(0.0);
    out.normal = support + contact;
    out.contact_normal = contact;
    NormalContact { out, n: (nx, ny), in_contact: true }
}

/// Adds the friction for the race surface speed `surface` (m/s: Ω R for a sleeve, (Ω − ω) R for
/// a rolling TDB): v_r = v_t + surface, F_t = −μ(v_r) F_c.
pub fn with_friction(p: &Tdb, c: NormalContact, surface: f64) -> TdbForce {
    let mut out = c.out;
    if !c.in_contact {
        out.sliding_velocity = if c.n == (0.0, 0.0) { surface } else { out.sliding_velocity + surface };
        return out;
    }
    let (nx, ny) = c.n;
    let v_r = out.sliding_velocity + surface;
    out.sliding_velocity = v_r;
    let contact = out.contact_normal;
    let mu = friction_coefficient(p, v_r);
    let friction = if mu == 0.0 { 0.0 } else { -mu * contact };
    let normal = out.normal;
    // f = −F_n n + F_t t with t = (−n_y, n_x).
    out.fx = -normal * nx - friction * ny;
    out.fy = -normal * ny + friction * nx;
    out.friction = friction;
    out
}

/// Friction coefficient and its slope dμ/dv (s/m) at the sliding velocity v.
pub fn friction_coefficient_and_slope(p: &Tdb, v: f64) -> (f64, f64) {
    let v_g = p.friction_velocity.abs();
    let v_t = v_g / TANH_VELOCITY_RATIO;
    let v_s = v_g * STRIBECK_VELOCITY_RATIO;
    let (mu_s, mu_d) = (p.friction_static, p.friction_dynamic);
    if v_g == 0.0 {
        return (if v == 0.0 { 0.0 } else { mu_d.copysign(v) }, 0.0);
    }
    let u = v / v_s;
    let e = (-u * u).exp();
    let bracket = mu_d + (mu_s - mu_d) * e;
    let th = (v / v_t).tanh();
    let mu = if v == 0.0 { 0.0 } else { bracket * th };
    let slope = (mu_s - mu_d) * (-2.0 * u / v_s) * e * th + bracket * (1.0 - th * th) / v_t;
    (mu, slope)
}

/// Drag torque on a race turning at ω (N m, same sign as ω): (T₀ + μ_b F_n R) tanh(ω/ω_ε) + c_v ω,
/// ω_ε = v_g / R; and its slope d/dω.
fn race_drag(p: &Tdb, r: &RollingElement, normal: f64, omega: f64) -> (f64, f64) {
    let coulomb = r.race_drag_torque + r.bearing_friction * normal * p.radius;
    let omega_eps = (p.friction_velocity.abs() / p.radius).max(f64::MIN_POSITIVE);
    let th = (omega / omega_eps).tanh();
    (coulomb * th + r.race_viscous_drag * omega, coulomb * (1.0 - th * th) / omega_eps + r.race_viscous_drag)
}

/// Race speed at the end of a step of length h (s) from `race0` (rad/s), by backward Euler
/// with the end-of-step contact `c`: the root of
/// g(ω) = I (ω − ω₀) − h [R μ(v_t + (Ω − ω) R) F_c − T_drag(ω)] = 0.
/// g is continuous, g(lo) ≤ 0 ≤ g(hi) on the bracket ω₀ ± h T_max / I (T_max bounds the
/// torques), and g′ ≥ I > 0 except where the Stribeck law falls: safeguarded Newton
/// (bisection whenever a Newton step leaves the bracket) converges to a root, to rounding.
/// h = 0 returns ω₀; without contact force and drag the race keeps its speed.
pub fn race_speed_after(p: &Tdb, r: &RollingElement, c: &NormalContact, spin: f64, race0: f64, h: f64) -> f64 {
    if h == 0.0 || !race0.is_finite() {
        return race0;
    }
    let (i_r, rad) = (r.race_inertia, p.radius);
    let (f_c, f_n, v_t) = (c.contact_normal(), c.normal(), c.tangential_velocity());
    if !(f_c.is_finite() && f_n.is_finite() && v_t.is_finite()) {
        return race0;
    }
    if f_c == 0.0 && f_n == 0.0 && r.race_drag_torque == 0.0 && r.race_viscous_drag == 0.0 {
        return race0;
    }
    let t_max = rad * p.friction_static.max(p.friction_dynamic) * f_c + r.race_drag_torque + r.bearing_friction * f_n * rad;
    let denominator = i_r + h * r.race_viscous_drag;
    let (mut lo, mut hi) = ((i_r * race0 - h * t_max) / denominator, (i_r * race0 + h * t_max) / denominator);
    let g = |w: f64| -> (f64, f64) {
        let (mu, slope) = friction_coefficient_and_slope(p, v_t + (spin - w) * rad);
        let (drag, drag_slope) = race_drag(p, r, f_n, w);
        (i_r * (w - race0) - h * (rad * mu * f_c - drag), i_r + h * (rad * rad * slope * f_c + drag_slope))
    };
    // g is evaluated to about ε (I (|ω| + |ω₀|) + h T_max): a smaller |g| is a root to rounding.
    let noise = 8.0 * f64::EPSILON * (i_r * (race0.abs() + hi.abs().max(lo.abs())) + h * t_max);
    let mut w = race0.clamp(lo, hi);
    for _ in 0..200 {
        let (gw, dg) = g(w);
        if gw.abs() <= noise {
            return w;
        }
        if gw < 0.0 { lo = w } else { hi = w }
        let newton = w - gw / dg;
        let next = if dg > 0.0 && newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - w).abs() <= 4.0 * f64::EPSILON * (next.abs() + 1e-3) || hi - lo <= 4.0 * f64::EPSILON * (hi.abs() + 1e-3) {
            return next;
        }
        w = next;
    }
    w
}

/// Force of a rolling-element TDB on the rotor, and the race speed after a step of length h
/// from `race0` (h = 0: the force at the race speed `race0`). See the module docs.
pub fn rolling_tdb_force(p: &Tdb, r: &RollingElement, x: f64, y: f64, vx: f64, vy: f64, spin: f64, race0: f64, h: f64) -> (TdbForce, f64) {
    let c = normal_force(p, x, y, vx, vy);
    let race = race_speed_after(p, r, &c, spin, race0, h);
    (with_friction(p, c, (spin - race) * p.radius), race)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Tdb {
        Tdb::default_params("TDB-T".into(), 0, 0.05)
    }

    /// Position and velocity at penetration `re` along angle `th`, radial rate `rd`, tangential `vt`.
    fn state(p: &Tdb, th: f64, re: f64, rd: f64, vt: f64) -> [f64; 4] {
        let (s, c) = th.sin_cos();
        let r = p.clearance + re;
        [r * c, r * s, rd * c - vt * s, rd * s + vt * c]
    }

    fn force(p: &Tdb, st: [f64; 4], spin: f64) -> TdbForce {
        tdb_force(p, st[0], st[1], st[2], st[3], spin)
    }

    #[test]
    fn forces_zero_with_clearance_left() {
        let p = params();
        let f = tdb_force(&p, 0.0, 0.0, 1.0, -2.0, 300.0);
        assert_eq!((f.fx, f.fy, f.normal, f.friction), (0.0, 0.0, 0.0, 0.0));
        assert_eq!((f.penetration, f.sliding_velocity), (-p.clearance, 300.0 * 0.05));
        for (th, re) in [(0.3, -1e-4), (2.0, -1e-9), (4.0, -p.clearance * 0.99), (5.5, 0.0)] {
            let f = force(&p, state(&p, th, re, 0.5, 0.2), 100.0);
            assert_eq!((f.fx, f.fy, f.normal, f.contact_normal, f.friction), (0.0, 0.0, 0.0, 0.0, 0.0));
            assert!((f.penetration - re).abs() < 1e-15);
            assert!((f.sliding_velocity - (0.2 + 100.0 * 0.05)).abs() < 1e-12);
        }
        let nan = tdb_force(&p, f64::NAN, 0.0, 0.0, 0.0, 0.0); // non-finite input: no panic
        assert!(nan.penetration.is_nan() && nan.normal == 0.0);
        let _ = tdb_force(&p, f64::INFINITY, 1e300, -1e300, f64::NAN, f64::NEG_INFINITY);
    }

    #[test]
    fn continuous_at_first_touch_except_support_damping() {
        let p = params();
        let mag = |f: TdbForce| f.fx.hypot(f.fy);
        // Static: |F| ≤ k_t r_e + k_c r_e^p (s ≤ 1), < 1 N at 1 nm and → 0.
        let mut last = f64::INFINITY;
        for re in [1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-15] {
            let f = mag(force(&p, state(&p, 1.0, re, 0.0, 0.0), 0.0));
            let bound = p.support_stiffness * re + p.contact_stiffness * re.powf(p.contact_exponent);
            assert!(f > 0.0 && f <= bound * (1.0 + 1e-12) && f < last, "re {re}: {f} N");
            last = f;
        }
        assert!(mag(force(&p, state(&p, 1.0, 1e-9, 0.0, 0.0), 0.0)) < 1.0);
        assert!(last < 1e-6);
        // Moving in at 0.1 m/s: the damping part jumps to ≈ c_t ṙ_e (paper's law).
        let rd = 0.1;
        let ct_rd = p.support_damping * rd;
        let jump = |re: f64| {
            mag(force(&p, state(&p, 1.0, re, rd, 0.0), 0.0)) - mag(force(&p, state(&p, 1.0, re, 0.0, 0.0), 0.0))
        };
        let re = 1e-9;
        let s_ref = 0.5 + (std::f64::consts::PI * 1e11 * re).atan() / std::f64::consts::PI;
        let b = 1.5 * 0.08 * 2.02e9;
        let expect = s_ref * (ct_rd + b * re.powf(10.0 / 9.0) * rd);
        assert!((jump(re) / expect - 1.0).abs() < 1e-6);
        assert!((jump(re) / ct_rd - 1.0).abs() < 2e-3, "jump {} vs c_t rdot {ct_rd}", jump(re));
        assert!((jump(1e-16) / (0.5 * ct_rd) - 1.0).abs() < 1e-3); // s(0+) = 1/2
    }

    #[test]
    fn static_force_antiparallel_to_normal() {
        let p = params();
        let re: f64 = 1e-4;
        let expect = 1.305e8 * re + 2.02e9 * re.powf(10.0 / 9.0);
        for th in [0.3, 2.0, 3.5, 5.5, 0.0, -std::f64::consts::FRAC_PI_2] {
            for rd in [0.0, 1e-3] {
                let f = force(&p, state(&p, th, re, rd, 0.0), 0.0);
                let (nx, ny) = (th.cos(), th.sin());
                let m = f.fx.hypot(f.fy);
                assert!((f.fx * ny - f.fy * nx).abs() < 1e-12 * m && f.fx * nx + f.fy * ny < 0.0);
                assert!(f.friction.abs() < 1e-12 * m); // v_r is round-off only
                if rd == 0.0 {
                    assert!((m / expect - 1.0).abs() < 1e-6, "th {th}: {m} vs {expect}");
                }
            }
        }
        // Separating fast at 0.1 µm: k_t r_e + c_t ṙ_e = 13 N − 3270 N < 0 is clamped (no adhesion),
        // the Hunt–Crossley part r_e^p k_c (1 − 1.5 λ · 1 m/s) stays positive.
        let f = force(&p, state(&p, 2.0, 1e-7, -1.0, 0.0), 0.0);
        let hc = 2.02e9 * 1e-7_f64.powf(10.0 / 9.0) * (1.0 - 1.5 * 0.08);
        assert!(f.normal == f.contact_normal && (f.normal / hc - 1.0).abs() < 1e-4);
        assert!(f.fx * 2.0_f64.cos() + f.fy * 2.0_f64.sin() < 0.0);
    }

    #[test]
    fn friction_opposes_slip_and_is_bounded() {
        let p = params();
        let (re, th): (f64, f64) = (5e-5, 1.0);
        let fc = 2.02e9 * re.powf(10.0 / 9.0); // static contact force, μ ≈ μ_d at |v_r| ≫ v_g
        for (spin, vt) in [(300.0, 0.0), (-300.0, 0.0), (300.0, -20.0), (-100.0, 2.0)] {
            let f = force(&p, state(&p, th, re, 0.0, vt), spin);
            let v_r = vt + spin * 0.05;
            let ft = -f.fx * th.sin() + f.fy * th.cos();
            assert!(ft * v_r < 0.0 && (ft - f.friction).abs() < 1e-9 * ft.abs());
            assert!((ft.abs() / (0.1 * fc) - 1.0).abs() < 1e-6, "{ft} vs {}", 0.1 * fc);
        }
        let vg = p.friction_velocity;
        for i in -100_000..=100_000 {
            for v in [i as f64 * 1e-3, i as f64 * 1e-7] {
                let mu = friction_coefficient(&p, v);
                assert!(mu.abs() <= 0.2 && mu == -friction_coefficient(&p, -v), "v {v}: {mu}");
            }
        }
        for v in [100.0 * vg, -100.0 * vg] {
            assert!((friction_coefficient(&p, v).abs() - 0.1).abs() < 1e-3);
        }
        let (peak, v_peak) = (1..=100_000)
            .map(|i| i as f64 * 1e-4 * vg)
            .map(|v| (friction_coefficient(&p, v), v))
            .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
        eprintln!("friction peak mu = {peak} at v = {} v_g", v_peak / vg);
        assert!(peak >= 0.95 * 0.2 && (0.1..=10.0).contains(&(v_peak / vg)));
        assert!((peak - 0.195584).abs() < 1e-5); // independent scan in Python: 0.1955837 at 0.734 v_g
    }

    /// Composite Simpson rule on [0, b] with n (even) intervals.
    fn simpson(g: impl Fn(f64) -> f64, b: f64, n: usize) -> f64 {
        let h = b / n as f64;
        let inner: f64 = (1..n).map(|i| g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
        (g(0.0) + g(b) + inner) * h / 3.0
    }

    #[test]
    fn hunt_crossley_cycle_dissipates_the_damping_work() {
        let p = params();
        let (a, w, th) = (1e-4, 100.0, 0.7);
        let tend = std::f64::consts::PI / w;
        let work = simpson(
            |t| {
                let (re, rd) = (a * (w * t).sin(), a * w * (w * t).cos());
                let f = force(&p, state(&p, th, re, rd, 0.0), 0.0);
                -(f.fx * th.cos() + f.fy * th.sin()) * rd // F_n dr_e
            },
            tend,
            200_000,
        );
        let b = 1.5 * 0.08 * 2.02e9;
        let reference = simpson(
            |t| {
                let (re, rd) = (a * (w * t).sin(), a * w * (w * t).cos());
                (3.27e3 + b * re.max(0.0).powf(10.0 / 9.0)) * rd * rd
            },
            tend,
            200_000,
        );
        let ct_part = 3.27e3 * a * a * w * std::f64::consts::FRAC_PI_2; // ∫ c_t ṙ² dt, closed form
        eprintln!("cycle work {work} J, reference {reference} J (c_t part {ct_part} J)");
        assert!(work > 0.0 && reference > ct_part);
        assert!((work / reference - 1.0).abs() < 0.01);
    }

    /// Drop a point mass m at speed v0 onto the TDB (along −y), RK4 with step dt; returns the peak
    /// normal force (N) and the rebound speed (m/s).
    fn drop(p: &Tdb, m: f64, v0: f64, dt: f64) -> (f64, f64) {
        let acc = |y: f64, v: f64| tdb_force(p, 0.0, y, 0.0, v, 0.0).fy / m;
        let (mut y, mut v, mut peak) = (-p.clearance, -v0, 0.0_f64);
        for _ in 0..10_000_000 {
            let (k1y, k1v) = (v, acc(y, v));
            let (k2y, k2v) = (v + 0.5 * dt * k1v, acc(y + 0.5 * dt * k1y, v + 0.5 * dt * k1v));
            let (k3y, k3v) = (v + 0.5 * dt * k2v, acc(y + 0.5 * dt * k2y, v + 0.5 * dt * k2v));
            let (k4y, k4v) = (v + dt * k3v, acc(y + dt * k3y, v + dt * k3v));
            y += dt / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            peak = peak.max(tdb_force(p, 0.0, y, 0.0, v, 0.0).normal);
            if -y < p.clearance && v > 0.0 {
                return (peak, v);
            }
        }
        panic!("no rebound");
    }

    #[test]
    fn hertz_drop_matches_energy_balance() {
        let mut p = params();
        p.support_stiffness = 1e-12;
        p.support_damping = 0.0;
        p.contact_parameter = 0.0;
        p.friction_static = 0.0;
        p.friction_dynamic = 0.0;
        let (m, v0, kc, pe): (f64, f64, f64, f64) = (100.0, 0.1, 2.02e9, 10.0 / 9.0);
        let d_max = ((pe + 1.0) * m * v0 * v0 / (2.0 * kc)).powf(1.0 / (pe + 1.0));
        let f_max = kc * d_max.powf(pe);
        let (peak, v_out) = drop(&p, m, v0, 1e-7);
        eprintln!("Hertz drop: peak {peak} N vs {f_max} N (delta_max {d_max} m), rebound {v_out} m/s");
        // Measured 4.5e-11 (RK4 at 0.1 µs, peak sampled per step). The switch s(r_e) < 1 near first
        // touch shifts delta_max by +1/((p+1) π² γ_k delta_max) = 2.3e-8 relative, and s(delta_max) =
        // 1 − 1/(π² γ_k delta_max) takes the same out of the peak: no first-order correction.
        assert!((peak / f_max - 1.0).abs() < 3e-10, "peak error {:e}", peak / f_max - 1.0);
        // Undamped: elastic rebound, measured 7.5e-14.
        assert!((v_out / v0 - 1.0).abs() < 5e-13, "rebound error {:e}", v_out / v0 - 1.0);
        p.contact_parameter = 0.08;
        let (peak_d, v_d) = drop(&p, m, v0, 1e-7);
        // Exact Hunt–Crossley restitution: F = k s(δ) δ^p (1 + a δ̇), a = 1.5 λ, separates as
        // m v dv / (1 + a v) = −k s(δ) δ^p dδ; over a whole contact δ returns to 0, so
        // g(v) = a v − ln(1 + a v) takes the same value at v0 and at −v_out (any k, p, switch).
        let a = 1.5 * p.contact_parameter;
        let g = |v: f64| a * v - (a * v).ln_1p();
        let (mut lo, mut hi) = (0.0, v0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(-mid) < g(v0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let e_exact = lo / v0;
        eprintln!("damped drop: peak {peak_d} N, restitution {} (exact {e_exact}, 1 - lambda v0 = {})", v_d / v0, 1.0 - 0.08 * v0);
        // Measured 1.2e-10 (RK4); 1 − λ v0 = 0.992 is the first-order value (6.3e-5 off).
        assert!((v_d / v0 / e_exact - 1.0).abs() < 1e-9, "restitution {} vs exact {e_exact}", v_d / v0);
        assert!((e_exact - 0.992063442).abs() < 1e-9);
    }
}
