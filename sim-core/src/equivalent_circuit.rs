//! Steady-state per-phase equivalent circuit of the induction motor (docs/model.md §3) and the data
//! sheet that `scraper-sim motor` prints beside the paper's Table 3.
//!
//! Circuit at slip s, reactances X = ω·L at the supply frequency:
//!
//! ```text
//! R_s + jX_sσ  in series with  jX_m ∥ [ jX_r0 + ((R_1/s + jX_1σ) ∥ (R_2/s + jX_2σ)) ]
//! ```
//!
//! (a single-cage rotor has only the R_1/s + jX_1σ branch), fed with the phase voltage U_LL/√3.
//! The torque is the air-gap power over the synchronous speed,
//! T = 3·Σ_k |I_k|²·R_k / (s·ω_sync), ω_sync = 2π·f/p.
//!
//! The cage branches are handled as admittances Y_k = s/(R_k + j·s·X_kσ), so that synchronous
//! speed (s = 0: no rotor current, no torque) and negative slips (generating) need no special
//! case; |I_k|²·R_k/s = |U_cage|²·Re(Y_k) is the same air-gap power without the division by s.

use crate::params::{Motor, Supply};
use serde::Serialize;
use std::f64::consts::PI;

/// Table 3's rated torque M_n (N·m).
pub const TABLE3_RATED_TORQUE_NM: f64 = 1286.0;
/// Table 3's rated current I_n (A RMS).
pub const TABLE3_RATED_CURRENT_A: f64 = 268.0;
/// Table 3's rated power factor cos φ_n.
pub const TABLE3_RATED_POWER_FACTOR: f64 = 0.9;
/// Table 3's rated power P_n (W) as printed; the electrical data describe a 200 kW machine.
pub const TABLE3_RATED_POWER_W: f64 = 250.0e3;
/// Table 3's rated speed n_n (rpm).
pub const TABLE3_RATED_SPEED_RPM: f64 = 1485.0;
/// Table 3's critical (breakdown) torque M_kn (N·m).
pub const TABLE3_BREAKDOWN_TORQUE_NM: f64 = 2572.0;
/// Table 3's critical (breakdown) slip s_kn.
pub const TABLE3_BREAKDOWN_SLIP: f64 = 0.037;
/// Table 3's starting (locked-rotor) torque M_r (N·m).
pub const TABLE3_LOCKED_ROTOR_TORQUE_NM: f64 = 2829.0;
/// Table 3's starting (locked-rotor) current I_r (A RMS).
pub const TABLE3_LOCKED_ROTOR_CURRENT_A: f64 = 1983.0;

/// Upper slip of the breakdown search: the breakdown torque is the first local maximum of T(s)
/// below this slip, coming from synchronous speed (docs/model.md §3).
pub const BREAKDOWN_SLIP_LIMIT: f64 = 0.2;

/// Number of slip intervals of the coarse breakdown scan over (0, 1].
const SCAN_STEPS_PER_UNIT_SLIP: usize = 20_000;
/// Golden-section tolerance on the breakdown slip.
const SLIP_TOLERANCE: f64 = 1.0e-10;

/// Minimal complex number for the phasor arithmetic of the circuit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    const ZERO: Self = Self { re: 0.0, im: 0.0 };

    const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }

    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }

    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.im - o.im)
    }

    fn mul(self, o: Self) -> Self {
        Self::new(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)
    }

    fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }

    fn abs(self) -> f64 {
        libm::hypot(self.re, self.im)
    }

    /// 1/z; the caller guarantees z ≠ 0.
    fn recip(self) -> Self {
        let n = self.norm_sqr();
        Self::new(self.re / n, -self.im / n)
    }

    fn div(self, o: Self) -> Self {
        self.mul(o.recip())
    }
}

/// Steady state of the motor at one slip, per phase, from the equivalent circuit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Slip s = 1 − p·ω_m/ω (1 = locked rotor, < 0 generating).
    pub slip: f64,
    /// Mechanical rotor speed (1 − s)·ω_sync (rad/s).
    pub speed_rad_s: f64,
    /// Electromagnetic torque (N·m).
    pub torque_nm: f64,
    /// Stator (line) current, RMS (A).
    pub current_a: f64,
    /// Power factor cos φ of the stator input (negative when generating).
    pub power_factor: f64,
    /// Current of each rotor cage referred to the stator, RMS (A); cage 2 is 0 for a single cage.
    pub cage_currents_a: [f64; 2],
    /// Electrical input power of the three phases (W).
    pub input_power_w: f64,
    /// Mechanical output power T·ω_m (W).
    pub mechanical_power_w: f64,
}

/// The motor's steady-state data sheet at the supply's voltage and frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DataSheet {
    /// Line-to-line RMS supply voltage (V).
    pub line_voltage_v: f64,
    /// Supply frequency (Hz).
    pub frequency_hz: f64,
    /// Synchronous mechanical speed ω_sync = 2π·f/p (rad/s).
    pub synchronous_speed_rad_s: f64,
    /// The rated point, at the motor's `rated_slip`.
    pub rated: OperatingPoint,
    /// The breakdown (pull-out) point: the first local maximum of T(s) coming from synchronous
    /// speed with s < [`BREAKDOWN_SLIP_LIMIT`]. If T(s) has none there (the paper's single-cage
    /// preset peaks near standstill), the search continues up to s = 1 and this is the maximum
    /// found there; `breakdown_below_slip_limit` then is false.
    pub breakdown: OperatingPoint,
    /// Whether the breakdown point lies below [`BREAKDOWN_SLIP_LIMIT`].
    pub breakdown_below_slip_limit: bool,
    /// Locked rotor, s = 1: starting torque and current.
    pub locked_rotor: OperatingPoint,
}

/// Synchronous mechanical speed ω_sync = 2π·f/p (rad/s).
pub fn synchronous_speed_rad_s(motor: &Motor, supply: &Supply) -> f64 {
    2.0 * PI * supply.frequency_hz / f64::from(motor.pole_pairs)
}

/// Solves the equivalent circuit of `motor` fed from `supply` at `slip` (any finite value; 0 is
/// synchronous speed, 1 locked rotor).
pub fn operating_point(motor: &Motor, supply: &Supply, slip: f64) -> OperatingPoint {
    let omega = 2.0 * PI * supply.frequency_hz;
    let omega_sync = synchronous_speed_rad_s(motor, supply);
    let u_phase = supply.line_voltage_v / 3.0f64.sqrt();

    // Cage admittances Y_k = 1/(R_k/s + jX_kσ) = s/(R_k + j·s·X_kσ).
    let cage = |r: f64, l: f64| Complex::new(slip, 0.0).div(Complex::new(r, slip * omega * l));
    let y1 = cage(motor.cage1_resistance_ohm, motor.cage1_leakage_inductance_h);
    let y2 = if motor.rotor_cages == 2 {
        cage(motor.cage2_resistance_ohm, motor.cage2_leakage_inductance_h)
    } else {
        Complex::ZERO
    };
    let y_cages = y1.add(y2);
    // Rotor branch jX_r0 + 1/Y_cages as an admittance: Y_cages/(1 + jX_r0·Y_cages).
    let x_r0 = Complex::new(0.0, omega * motor.rotor_common_leakage_inductance_h);
    let y_rotor = y_cages.div(Complex::new(1.0, 0.0).add(x_r0.mul(y_cages)));
    let y_m = Complex::new(0.0, omega * motor.magnetising_inductance_h).recip();
    let z_air_gap = y_m.add(y_rotor).recip();
    let z =
        Complex::new(motor.stator_resistance_ohm, omega * motor.stator_leakage_inductance_h).add(z_air_gap);

    let i_s = Complex::new(u_phase, 0.0).div(z);
    let e_air_gap = i_s.mul(z_air_gap);
    let i_rotor = e_air_gap.mul(y_rotor);
    // Voltage across the parallel cages: I_r / Y_cages, i.e. E − jX_r0·I_r.
    let u_cages = e_air_gap.sub(x_r0.mul(i_rotor));
    let i1 = u_cages.mul(y1);
    let i2 = u_cages.mul(y2);

    // Air-gap power 3·Σ|I_k|²·R_k/s = 3·|U_cages|²·Re(Σ Y_k).
    let air_gap_power_w = 3.0 * u_cages.norm_sqr() * y_cages.re;
    let torque_nm = air_gap_power_w / omega_sync;
    let speed_rad_s = (1.0 - slip) * omega_sync;
    let current_a = i_s.abs();
    OperatingPoint {
        slip,
        speed_rad_s,
        torque_nm,
        current_a,
        power_factor: z.re / z.abs(),
        cage_currents_a: [i1.abs(), i2.abs()],
        input_power_w: 3.0 * u_phase * i_s.re,
        mechanical_power_w: torque_nm * speed_rad_s,
    }
}

/// The data sheet of `motor` fed from `supply`: rated point (at `motor.rated_slip`), breakdown
/// and locked rotor.
pub fn data_sheet(motor: &Motor, supply: &Supply) -> DataSheet {
    let (breakdown_slip, below) = breakdown_slip(motor, supply);
    DataSheet {
        line_voltage_v: supply.line_voltage_v,
        frequency_hz: supply.frequency_hz,
        synchronous_speed_rad_s: synchronous_speed_rad_s(motor, supply),
        rated: operating_point(motor, supply, motor.rated_slip),
        breakdown: operating_point(motor, supply, breakdown_slip),
        breakdown_below_slip_limit: below,
        locked_rotor: operating_point(motor, supply, 1.0),
    }
}

/// Slip of the first local maximum of T(s) from s = 0 upwards, and whether it is below
/// [`BREAKDOWN_SLIP_LIMIT`]: a fine scan brackets it, a golden-section search refines it.
fn breakdown_slip(motor: &Motor, supply: &Supply) -> (f64, bool) {
    let torque = |s: f64| operating_point(motor, supply, s).torque_nm;
    let ds = 1.0 / SCAN_STEPS_PER_UNIT_SLIP as f64;
    let mut prev = (0.0, torque(0.0));
    let mut cur = (ds, torque(ds));
    for k in 2..=SCAN_STEPS_PER_UNIT_SLIP {
        let s = k as f64 * ds;
        let next = (s, torque(s));
        if cur.1 > prev.1 && cur.1 >= next.1 {
            let s_max = golden_section_max(torque, prev.0, next.0);
            return (s_max, s_max < BREAKDOWN_SLIP_LIMIT);
        }
        prev = cur;
        cur = next;
    }
    // Torque still rising at standstill: the motoring maximum is the locked rotor.
    (1.0, false)
}

/// Maximises a unimodal `f` on [a, b] by golden-section search.
fn golden_section_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let inv_phi = (5.0f64.sqrt() - 1.0) / 2.0;
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > SLIP_TOLERANCE {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - inv_phi * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + inv_phi * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;

    fn assert_within(what: &str, got: f64, want: f64, rel: f64) {
        let dev = (got - want) / want;
        assert!(dev.abs() <= rel, "{what}: {got} vs {want} ({:+.3} %)", 100.0 * dev);
    }

    /// docs/model.md §3's "this set" column, to 1 %.
    #[test]
    fn default_motor_reproduces_model_md_checks() {
        let p = Params::joy_bls();
        let ds = data_sheet(&p.motor, &p.supply);
        assert_within("rated torque", ds.rated.torque_nm, 1290.0, 0.01);
        assert_within("rated current", ds.rated.current_a, 269.0, 0.01);
        assert_within("rated cos φ", ds.rated.power_factor, 0.883, 0.01);
        assert!(ds.breakdown_below_slip_limit);
        assert_within("breakdown torque", ds.breakdown.torque_nm, 2579.0, 0.01);
        assert_within("breakdown slip", ds.breakdown.slip, 0.041, 0.01);
        assert_within("locked-rotor torque", ds.locked_rotor.torque_nm, 2984.0, 0.01);
        assert_within("locked-rotor current", ds.locked_rotor.current_a, 1625.0, 0.01);
    }

    #[test]
    fn breakdown_is_a_local_maximum_before_the_pull_up_minimum() {
        let p = Params::joy_bls();
        let ds = data_sheet(&p.motor, &p.supply);
        let t = |s: f64| operating_point(&p.motor, &p.supply, s).torque_nm;
        let s_b = ds.breakdown.slip;
        assert!(t(s_b - 1e-3) < ds.breakdown.torque_nm);
        assert!(t(s_b + 1e-3) < ds.breakdown.torque_nm);
        // The double cage dips (pull-up torque) and then rises above breakdown near standstill.
        assert!(t(0.15) < ds.breakdown.torque_nm);
        assert!(ds.locked_rotor.torque_nm > ds.breakdown.torque_nm);
    }

    #[test]
    fn torque_is_the_sum_of_cage_losses_over_slip() {
        let p = Params::joy_bls();
        let m = &p.motor;
        for s in [-0.02, 0.01, 0.041, 0.3, 1.0] {
            let op = operating_point(m, &p.supply, s);
            let [i1, i2] = op.cage_currents_a;
            let w_sync = synchronous_speed_rad_s(m, &p.supply);
            let t =
                3.0 * (i1 * i1 * m.cage1_resistance_ohm + i2 * i2 * m.cage2_resistance_ohm) / (s * w_sync);
            assert!((t - op.torque_nm).abs() <= 1e-9 * t.abs(), "s = {s}: {t} vs {}", op.torque_nm);
        }
    }

    #[test]
    fn power_balance_and_synchronous_speed() {
        let p = Params::joy_bls();
        let m = &p.motor;
        let op = operating_point(m, &p.supply, 0.01);
        // Input = stator copper loss + air-gap power.
        let w_sync = synchronous_speed_rad_s(m, &p.supply);
        let stator_loss = 3.0 * op.current_a * op.current_a * m.stator_resistance_ohm;
        let air_gap = op.torque_nm * w_sync;
        assert!((op.input_power_w - stator_loss - air_gap).abs() < 1e-6 * op.input_power_w);
        let sync = operating_point(m, &p.supply, 0.0);
        assert_eq!(sync.torque_nm, 0.0);
        assert!(sync.current_a > 0.0 && sync.power_factor < 0.1);
        assert!(operating_point(m, &p.supply, -0.01).torque_nm < 0.0);
    }

    #[test]
    fn single_cage_paper_preset_peaks_near_standstill() {
        let p = crate::params::load_params_str(
            include_str!("../../configs/joy-bls-paper.toml"),
            "configs/joy-bls-paper.toml",
        )
        .expect("the paper preset is valid");
        let ds = data_sheet(&p.motor, &p.supply);
        // docs/model.md §3: about 85 N·m at the rated slip.
        assert_within("paper rated torque", ds.rated.torque_nm, 85.0, 0.01);
        assert_eq!(ds.rated.cage_currents_a[1], 0.0);
        assert!(!ds.breakdown_below_slip_limit);
        assert!(ds.breakdown.slip > 0.5 && ds.breakdown.torque_nm >= ds.locked_rotor.torque_nm);
    }
}
