//! JSON has no NaN or infinity: serde_json writes them as `null`. Fields that may hold one
//! read `null` back as NaN, so a report written by the tool always reads back.

use serde::{Deserialize, Deserializer};

/// Deserializes a number, or `null` as NaN.
pub fn nullable<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize)]
    struct T {
        #[serde(deserialize_with = "super::nullable")]
        v: f64,
    }

    #[test]
    fn null_reads_as_nan() {
        let t: T = serde_json::from_str(r#"{"v": null}"#).unwrap();
        assert!(t.v.is_nan());
        let t: T = serde_json::from_str(r#"{"v": 2.5}"#).unwrap();
        assert_eq!(t.v, 2.5);
    }
}
