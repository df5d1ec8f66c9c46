//! Encoder quantisation.

/// An incremental encoder: a position is read as a whole number of counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoder {
    /// Counts per unit of the measured quantity (per metre or per radian), `> 0`.
    pub counts_per_unit: f64,
}

impl Encoder {
    /// The count reading for the true value `value` (counts are centred on the zero
    /// mark: the reading is the nearest count). Saturates at the `i64` range; a NaN
    /// reads as 0.
    #[inline]
    pub fn count(&self, value: f64) -> i64 {
        // `as` saturates and maps NaN to 0, which is what a counter register does not
        // do, but a NaN never comes from a real shaft: it is a simulator fault.
        (value * self.counts_per_unit).round() as i64
    }

    /// The value a count stands for.
    #[inline]
    pub fn value(&self, count: i64) -> f64 {
        count as f64 / self.counts_per_unit
    }

    /// The resolution: one count in units.
    pub fn resolution(&self) -> f64 {
        1.0 / self.counts_per_unit
    }
}
