//! Bearing kinematics, MODEL.md E1–E5: cage ratio, FTF, VC, BPFO, BPFI, BSF and the shaft
//! frequency, in Hz and as orders of the shaft speed. The outer race is fixed.

use super::model::Bearing;

/// How the cage ratio `B` is computed (E1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CageRatio {
    /// `B = Di/(Di + Do)` from the raceway diameters (the default when both are given).
    Raceways,
    /// The textbook `B = ½(1 − (d/D)·cos α)`.
    Textbook,
}

/// The characteristic frequencies at one shaft speed (E1–E5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frequencies {
    /// Which form of E1 was used.
    pub cage_ratio_form: CageRatio,
    /// The cage ratio `B`.
    pub cage_ratio: f64,
    /// Shaft frequency 1X [Hz].
    pub shaft_hz: f64,
    /// Cage (fundamental train) frequency FTF = `B·f_s` [Hz] (E2).
    pub cage_hz: f64,
    /// Varying-compliance frequency `Nb·FTF` [Hz] (E3).
    pub vc_hz: f64,
    /// Ball-pass frequency of the outer race, identical to VC (E4).
    pub bpfo_hz: f64,
    /// Ball-pass frequency of the inner race `Nb·(f_s − FTF)` (E5).
    pub bpfi_hz: f64,
    /// Ball spin frequency (E5).
    pub bsf_hz: f64,
}

impl Frequencies {
    /// The frequencies of `bearing` at `rpm`, with E1 from the raceways when they are given.
    pub fn new(bearing: &Bearing, rpm: f64) -> Frequencies {
        let form = match (bearing.inner_race_diameter_m, bearing.outer_race_diameter_m) {
            (Some(_), Some(_)) => CageRatio::Raceways,
            _ => CageRatio::Textbook,
        };
        Self::with_cage_ratio(bearing, rpm, form)
    }

    /// As [`Frequencies::new`] with an explicit form of E1 (falls back to the textbook form
    /// when the raceway diameters are missing).
    pub fn with_cage_ratio(bearing: &Bearing, rpm: f64, form: CageRatio) -> Frequencies {
        let ratio =
            bearing.ball_diameter_m / bearing.pitch_diameter_m * bearing.contact_angle_rad.cos();
        let (form, b) = match (
            form,
            bearing.inner_race_diameter_m,
            bearing.outer_race_diameter_m,
        ) {
            (CageRatio::Raceways, Some(di), Some(d_o)) => (CageRatio::Raceways, di / (di + d_o)),
            _ => (CageRatio::Textbook, 0.5 * (1.0 - ratio)),
        };
        let fs = rpm / 60.0;
        let nb = f64::from(bearing.balls);
        let cage = b * fs;
        Frequencies {
            cage_ratio_form: form,
            cage_ratio: b,
            shaft_hz: fs,
            cage_hz: cage,
            vc_hz: nb * cage,
            bpfo_hz: nb * cage,
            // E5: the rate at which a point of the inner race meets the balls, from the same
            // cage ratio as FTF and VC.
            bpfi_hz: nb * (fs - cage),
            bsf_hz: bearing.pitch_diameter_m / (2.0 * bearing.ball_diameter_m)
                * (1.0 - ratio * ratio)
                * fs,
        }
    }

    /// `(name, Hz, shaft order)` for each characteristic frequency, in a fixed order.
    pub fn table(&self) -> [(&'static str, f64, f64); 6] {
        let o = |f: f64| {
            if self.shaft_hz > 0.0 {
                f / self.shaft_hz
            } else {
                0.0
            }
        };
        [
            ("1X", self.shaft_hz, 1.0),
            ("FTF", self.cage_hz, o(self.cage_hz)),
            ("VC", self.vc_hz, o(self.vc_hz)),
            ("BPFO", self.bpfo_hz, o(self.bpfo_hz)),
            ("BPFI", self.bpfi_hz, o(self.bpfi_hz)),
            ("BSF", self.bsf_hz, o(self.bsf_hz)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_cage_ratios_agree_for_the_6312() {
        let b = Bearing::default();
        let r = Frequencies::with_cage_ratio(&b, 4055.0, CageRatio::Raceways);
        let t = Frequencies::with_cage_ratio(&b, 4055.0, CageRatio::Textbook);
        assert!((r.cage_ratio - t.cage_ratio).abs() < 1e-4);
        // E4: BPFO is VC by kinematics.
        assert_eq!(r.vc_hz, r.bpfo_hz);
        assert!((r.vc_hz - 208.08).abs() < 0.01);
        // BPFO + BPFI = Nb·f_s for either form (a closed-form identity).
        for f in [r, t] {
            let s = f.bpfo_hz + f.bpfi_hz;
            assert!((s - 8.0 * f.shaft_hz).abs() < 1e-9);
        }
        // The raceway form at 4055 rpm (MODEL.md E5): 8·(1 − 73.62/191.29)·4055/60 Hz.
        assert!((r.bpfi_hz - 332.585).abs() < 5e-4, "{}", r.bpfi_hz);
        // The textbook form (Nb/2)(1 + d/D)·f_s, the value reported before E5 fixed the form.
        assert!((t.bpfi_hz - 332.568).abs() < 5e-4, "{}", t.bpfi_hz);
    }

    #[test]
    fn orders_are_relative_to_the_shaft() {
        let f = Frequencies::new(&Bearing::default(), 6000.0);
        let tab = f.table();
        assert_eq!(tab[0].2, 1.0);
        assert!((tab[2].2 - 8.0 * f.cage_ratio).abs() < 1e-12);
    }
}
