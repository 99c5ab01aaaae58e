//! First- and second-order sections by the bilinear transform, a [`Section`] of either
//! kind, and a [`Cascade`] of them.

use super::{gain_of, require_finite, require_positive, FilterError, Pass, Tustin};

/// A first-order section `(b0 + b1 z⁻¹)/(1 + a1 z⁻¹)`, direct form II transposed.
#[derive(Debug, Clone, PartialEq)]
pub struct FirstOrder {
    b: [f64; 2],
    a1: f64,
    state: f64,
}

impl FirstOrder {
    /// The standard section `ω/(s + ω)` (low-pass) or `s/(s + ω)` (high-pass), corner
    /// `omega_rad_s` > 0, discretised by `tustin`.
    pub fn new(pass: Pass, omega_rad_s: f64, tustin: Tustin) -> Result<Self, FilterError> {
        require_positive("omega_rad_s", omega_rad_s)?;
        let numerator = match pass {
            Pass::LowPass => [0.0, omega_rad_s],
            Pass::HighPass => [1.0, 0.0],
        };
        Self::from_continuous(numerator, [1.0, omega_rad_s], tustin)
    }

    /// `(n[0]·s + n[1]) / (d[0]·s + d[1])` discretised by `tustin`.
    pub fn from_continuous(
        numerator: [f64; 2],
        denominator: [f64; 2],
        tustin: Tustin,
    ) -> Result<Self, FilterError> {
        require_finite("numerator", &numerator)?;
        require_finite("denominator", &denominator)?;
        let k = tustin.k_per_s();
        let [n1, n0] = numerator;
        let [d1, d0] = denominator;
        Self::from_discrete([n1 * k + n0, n0 - n1 * k], [d1 * k + d0, d0 - d1 * k])
    }

    /// `(b[0] + b[1] z⁻¹)/(a[0] + a[1] z⁻¹)`, normalised by a[0] ≠ 0.
    pub fn from_discrete(b: [f64; 2], a: [f64; 2]) -> Result<Self, FilterError> {
        require_finite("b", &b)?;
        require_finite("a", &a)?;
        let leading = a[0];
        if leading == 0.0 || !(a[1] / leading).is_finite() {
            return Err(FilterError::DegenerateDenominator { leading });
        }
        Ok(Self {
            b: [b[0] / leading, b[1] / leading],
            a1: a[1] / leading,
            state: 0.0,
        })
    }

    /// One sample in, one out.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.state;
        self.state = self.b[1] * x - self.a1 * y;
        y
    }

    /// Back to rest (zero state).
    pub fn reset(&mut self) {
        self.state = 0.0;
    }

    /// [b0, b1].
    pub fn numerator(&self) -> [f64; 2] {
        self.b
    }

    /// [1, a1].
    pub fn denominator(&self) -> [f64; 2] {
        [1.0, self.a1]
    }

    /// The pole, z = −a1.
    pub fn pole(&self) -> f64 {
        -self.a1
    }

    /// True when the pole is strictly inside the unit circle.
    pub fn is_stable(&self) -> bool {
        self.a1.abs() < 1.0
    }

    /// Gain at DC, H(z = 1).
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1]) / (1.0 + self.a1)
    }

    /// Gain at the Nyquist frequency, H(z = −1).
    pub fn nyquist_gain(&self) -> f64 {
        (self.b[0] - self.b[1]) / (1.0 - self.a1)
    }

    /// |H(e^{jωT})| at `omega_rad_s` for the sample period `step_s`.
    pub fn gain_at(&self, omega_rad_s: f64, step_s: f64) -> f64 {
        gain_of(&self.b, &self.denominator(), omega_rad_s, step_s)
    }
}

/// A second-order section `(b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)`, direct form II
/// transposed.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    b: [f64; 3],
    a: [f64; 2],
    state: [f64; 2],
}

impl SecondOrder {
    /// The standard section `ω²/(s² + 2ζωs + ω²)` (low-pass) or `s²/(s² + 2ζωs + ω²)`
    /// (high-pass), natural frequency `omega_rad_s` > 0, damping ratio `damping` > 0,
    /// discretised by `tustin`.
    pub fn new(
        pass: Pass,
        omega_rad_s: f64,
        damping: f64,
        tustin: Tustin,
    ) -> Result<Self, FilterError> {
        require_positive("omega_rad_s", omega_rad_s)?;
        require_positive("damping", damping)?;
        let omega_sq = omega_rad_s * omega_rad_s;
        let numerator = match pass {
            Pass::LowPass => [0.0, 0.0, omega_sq],
            Pass::HighPass => [1.0, 0.0, 0.0],
        };
        Self::from_continuous(
            numerator,
            [1.0, 2.0 * damping * omega_rad_s, omega_sq],
            tustin,
        )
    }

    /// `(n[0]·s² + n[1]·s + n[2]) / (d[0]·s² + d[1]·s + d[2])` discretised by `tustin`.
    pub fn from_continuous(
        numerator: [f64; 3],
        denominator: [f64; 3],
        tustin: Tustin,
    ) -> Result<Self, FilterError> {
        require_finite("numerator", &numerator)?;
        require_finite("denominator", &denominator)?;
        let k = tustin.k_per_s();
        let k_sq = k * k;
        // Multiply through by (1 + z⁻¹)²: s² → K²(1 − z⁻¹)², s → K(1 − z⁻²), 1 → (1 + z⁻¹)².
        let transform = |[c2, c1, c0]: [f64; 3]| {
            [
                c2 * k_sq + c1 * k + c0,
                2.0 * (c0 - c2 * k_sq),
                c2 * k_sq - c1 * k + c0,
            ]
        };
        Self::from_discrete(transform(numerator), transform(denominator))
    }

    /// `(b[0] + b[1] z⁻¹ + b[2] z⁻²)/(a[0] + a[1] z⁻¹ + a[2] z⁻²)`, normalised by a[0] ≠ 0.
    pub fn from_discrete(b: [f64; 3], a: [f64; 3]) -> Result<Self, FilterError> {
        require_finite("b", &b)?;
        require_finite("a", &a)?;
        let leading = a[0];
        let a_norm = [a[1] / leading, a[2] / leading];
        if leading == 0.0 || !a_norm.iter().all(|c| c.is_finite()) {
            return Err(FilterError::DegenerateDenominator { leading });
        }
        Ok(Self {
            b: [b[0] / leading, b[1] / leading, b[2] / leading],
            a: a_norm,
            state: [0.0; 2],
        })
    }

    /// One sample in, one out.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.state[0];
        self.state[0] = self.b[1] * x - self.a[0] * y + self.state[1];
        self.state[1] = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Back to rest (zero state).
    pub fn reset(&mut self) {
        self.state = [0.0; 2];
    }

    /// [b0, b1, b2].
    pub fn numerator(&self) -> [f64; 3] {
        self.b
    }

    /// [1, a1, a2].
    pub fn denominator(&self) -> [f64; 3] {
        [1.0, self.a[0], self.a[1]]
    }

    /// True when both poles are strictly inside the unit circle (Jury: |a2| < 1,
    /// |a1| < 1 + a2).
    pub fn is_stable(&self) -> bool {
        let [a1, a2] = self.a;
        a2.abs() < 1.0 && a1.abs() < 1.0 + a2
    }

    /// Gain at DC, H(z = 1).
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }

    /// Gain at the Nyquist frequency, H(z = −1).
    pub fn nyquist_gain(&self) -> f64 {
        (self.b[0] - self.b[1] + self.b[2]) / (1.0 - self.a[0] + self.a[1])
    }

    /// |H(e^{jωT})| at `omega_rad_s` for the sample period `step_s`.
    pub fn gain_at(&self, omega_rad_s: f64, step_s: f64) -> f64 {
        gain_of(&self.b, &self.denominator(), omega_rad_s, step_s)
    }
}

/// A first- or second-order section.
#[derive(Debug, Clone, PartialEq)]
pub enum Section {
    /// A first-order section.
    First(FirstOrder),
    /// A second-order section.
    Second(SecondOrder),
}

impl Section {
    /// A standard low- or high-pass section of `order` 1 or 2 (`damping` is used by
    /// order 2 only).
    pub fn standard(
        pass: Pass,
        order: u32,
        omega_rad_s: f64,
        damping: f64,
        tustin: Tustin,
    ) -> Result<Self, FilterError> {
        match order {
            1 => Ok(Section::First(FirstOrder::new(pass, omega_rad_s, tustin)?)),
            2 => Ok(Section::Second(SecondOrder::new(
                pass,
                omega_rad_s,
                damping,
                tustin,
            )?)),
            _ => Err(FilterError::InvalidParameter {
                name: "order",
                value: f64::from(order),
                allowed: "1 or 2",
            }),
        }
    }

    /// One sample in, one out.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        match self {
            Section::First(section) => section.step(x),
            Section::Second(section) => section.step(x),
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        match self {
            Section::First(section) => section.reset(),
            Section::Second(section) => section.reset(),
        }
    }

    /// True when every pole is strictly inside the unit circle.
    pub fn is_stable(&self) -> bool {
        match self {
            Section::First(section) => section.is_stable(),
            Section::Second(section) => section.is_stable(),
        }
    }

    /// Gain at DC.
    pub fn dc_gain(&self) -> f64 {
        match self {
            Section::First(section) => section.dc_gain(),
            Section::Second(section) => section.dc_gain(),
        }
    }

    /// Gain at the Nyquist frequency.
    pub fn nyquist_gain(&self) -> f64 {
        match self {
            Section::First(section) => section.nyquist_gain(),
            Section::Second(section) => section.nyquist_gain(),
        }
    }

    /// |H(e^{jωT})| at `omega_rad_s` for the sample period `step_s`.
    pub fn gain_at(&self, omega_rad_s: f64, step_s: f64) -> f64 {
        match self {
            Section::First(section) => section.gain_at(omega_rad_s, step_s),
            Section::Second(section) => section.gain_at(omega_rad_s, step_s),
        }
    }
}

/// Sections in series: the output of each is the input of the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Cascade {
    sections: Vec<Section>,
}

impl Cascade {
    /// The sections, applied first to last.
    pub fn new(sections: Vec<Section>) -> Self {
        Self { sections }
    }

    /// One sample in, one out.
    #[inline]
    pub fn step(&mut self, x: f64) -> f64 {
        self.sections
            .iter_mut()
            .fold(x, |signal, section| section.step(signal))
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.sections.iter_mut().for_each(Section::reset);
    }

    /// The sections.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// True when every section is stable.
    pub fn is_stable(&self) -> bool {
        self.sections.iter().all(Section::is_stable)
    }

    /// Gain at DC (the product of the sections').
    pub fn dc_gain(&self) -> f64 {
        self.sections.iter().map(Section::dc_gain).product()
    }

    /// Gain at the Nyquist frequency.
    pub fn nyquist_gain(&self) -> f64 {
        self.sections.iter().map(Section::nyquist_gain).product()
    }

    /// |H(e^{jωT})| at `omega_rad_s` for the sample period `step_s`.
    pub fn gain_at(&self, omega_rad_s: f64, step_s: f64) -> f64 {
        self.sections
            .iter()
            .map(|section| section.gain_at(omega_rad_s, step_s))
            .product()
    }
}
