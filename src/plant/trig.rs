//! `sin` and `cos` together in one call, for the plants' hot loops: Cody–Waite reduction by
//! π/2 and fdlibm's minimax kernels on [−π/4, π/4]. Within 2 ulp of the platform's `sin` /
//! `cos` for |x| < 2¹⁹·π/2 (checked in the tests); larger or non-finite arguments go to `std`.
//! `f64::sin_cos` is two separate library calls, most of the cost of a cart-pole step.

// The constants are fdlibm's, as published (more digits than an f64 holds).
#![allow(clippy::excessive_precision)]

// π/2 in three pieces of 33 bits (fdlibm's pio2_1, pio2_2, pio2_3): k·piece is exact for
// |k| < 2²⁰.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    x + z * x * (S1 + z * r)
}

#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    // fdlibm's split of 1 − z/2 keeps the result within an ulp for |x| up to π/4.
    let qx = if x.abs() < 0.3 {
        0.0
    } else if x.abs() > 0.78125 {
        0.28125
    } else {
        0.25 * z
    };
    let hz = 0.5 * z - qx;
    (1.0 - qx) - (hz - z * r)
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 823_550.0 {
        return x.sin_cos();
    }
    if x.abs() <= std::f64::consts::FRAC_PI_4 {
        return (kernel_sin(x), kernel_cos(x));
    }
    let k = (x * TWO_OVER_PI).round();
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = (kernel_sin(r), kernel_cos(r));
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::sin_cos;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (ia, ib) = (a.to_bits() as i64, b.to_bits() as i64);
        if (ia < 0) != (ib < 0) {
            // Opposite signs: only near zero, where the absolute difference is what counts.
            return if (a - b).abs() < 1e-300 { 0 } else { u64::MAX };
        }
        ia.abs_diff(ib)
    }

    #[test]
    fn agrees_with_std_to_two_ulp() {
        let mut rng = StdRng::seed_from_u64(5);
        let mut worst = (0u64, 0.0f64);
        for i in 0..1_000_000 {
            let x: f64 = match i % 4 {
                0 => rng.random_range(-1.0..1.0),
                1 => rng.random_range(-10.0..10.0),
                2 => rng.random_range(-1000.0..1000.0),
                _ => rng.random_range(-8e5..8e5),
            };
            let (s, c) = sin_cos(x);
            // Near a zero of sin or cos the relative error is meaningless; compare absolutely.
            let ds = if x.sin().abs() < 1e-8 {
                ((s - x.sin()).abs() < 1e-22 * x.abs().max(1.0)) as u64 ^ 1
            } else {
                ulps(s, x.sin())
            };
            let dc = if x.cos().abs() < 1e-8 {
                ((c - x.cos()).abs() < 1e-22 * x.abs().max(1.0)) as u64 ^ 1
            } else {
                ulps(c, x.cos())
            };
            let d = ds.max(dc);
            if d > worst.0 {
                worst = (d, x);
            }
        }
        assert!(worst.0 <= 2, "{} ulp at x = {}", worst.0, worst.1);
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert_eq!(sin_cos(1e10), 1e10f64.sin_cos());
    }
}
