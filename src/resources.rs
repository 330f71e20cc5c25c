//! The five FPGA resources every report speaks of, as used amounts or capacities.

use serde::{Deserialize, Serialize};

/// One FPGA resource kind, in the order reports list them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Lut,
    Ff,
    Dsp,
    Bram36,
    Uram,
}

impl Kind {
    pub const ALL: [Kind; 5] = [Kind::Lut, Kind::Ff, Kind::Dsp, Kind::Bram36, Kind::Uram];

    /// The JSON key (DESIGN.md §3).
    pub fn key(self) -> &'static str {
        match self {
            Kind::Lut => "lut",
            Kind::Ff => "ff",
            Kind::Dsp => "dsp",
            Kind::Bram36 => "bram36",
            Kind::Uram => "uram",
        }
    }

    /// A label with the unit a person reads.
    pub fn label(self) -> &'static str {
        match self {
            Kind::Lut => "LUT",
            Kind::Ff => "FF",
            Kind::Dsp => "DSP",
            Kind::Bram36 => "BRAM (36 kbit tiles)",
            Kind::Uram => "URAM",
        }
    }

    pub fn parse(s: &str) -> Option<Kind> {
        Kind::ALL
            .into_iter()
            .find(|k| k.key() == s.to_ascii_lowercase())
    }
}

/// Amounts of each resource. `bram36` counts Block RAM tiles as Vivado does (a RAMB18 is 0.5).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Resources {
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub lut: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub ff: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub dsp: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub bram36: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub uram: f64,
}

impl Resources {
    pub fn get(&self, k: Kind) -> f64 {
        match k {
            Kind::Lut => self.lut,
            Kind::Ff => self.ff,
            Kind::Dsp => self.dsp,
            Kind::Bram36 => self.bram36,
            Kind::Uram => self.uram,
        }
    }

    pub fn set(&mut self, k: Kind, v: f64) {
        match k {
            Kind::Lut => self.lut = v,
            Kind::Ff => self.ff = v,
            Kind::Dsp => self.dsp = v,
            Kind::Bram36 => self.bram36 = v,
            Kind::Uram => self.uram = v,
        }
    }

    /// Element-wise map over the five kinds.
    pub fn map(&self, mut f: impl FnMut(Kind, f64) -> f64) -> Resources {
        let mut r = Resources::default();
        for k in Kind::ALL {
            r.set(k, f(k, self.get(k)));
        }
        r
    }

    /// Utilization as fractions of `capacity`; a resource the part lacks is 0 when unused, ∞ when used.
    pub fn utilization(&self, capacity: &Resources) -> Resources {
        self.map(|k, used| {
            let cap = capacity.get(k);
            if cap > 0.0 {
                used / cap
            } else if used > 0.0 {
                f64::INFINITY
            } else {
                0.0
            }
        })
    }
}

impl std::ops::Add for Resources {
    type Output = Resources;
    fn add(self, o: Resources) -> Resources {
        Resources {
            lut: self.lut + o.lut,
            ff: self.ff + o.ff,
            dsp: self.dsp + o.dsp,
            bram36: self.bram36 + o.bram36,
            uram: self.uram + o.uram,
        }
    }
}

impl std::ops::AddAssign for Resources {
    fn add_assign(&mut self, o: Resources) {
        *self = *self + o;
    }
}

impl std::iter::Sum for Resources {
    fn sum<I: Iterator<Item = Resources>>(iter: I) -> Resources {
        iter.fold(Resources::default(), |a, b| a + b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utilization_is_used_over_capacity() {
        let used = Resources {
            lut: 10.0,
            ff: 0.0,
            dsp: 5.0,
            bram36: 1.5,
            uram: 2.0,
        };
        let cap = Resources {
            lut: 100.0,
            ff: 10.0,
            dsp: 10.0,
            bram36: 3.0,
            uram: 0.0,
        };
        let u = used.utilization(&cap);
        assert_eq!(u.lut, 0.1);
        assert_eq!(u.ff, 0.0);
        assert_eq!(u.dsp, 0.5);
        assert_eq!(u.bram36, 0.5);
        assert!(u.uram.is_infinite());
    }

    #[test]
    fn kinds_round_trip_through_keys() {
        for k in Kind::ALL {
            assert_eq!(Kind::parse(k.key()), Some(k));
        }
    }
}
