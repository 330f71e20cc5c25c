//! Range and combination checks for a design point. Each failure names the field
//! and says what is allowed.

use super::{DesignPoint, Invalid, Storage};

type V = std::result::Result<(), Invalid>;

fn range_u(field: &str, v: u32, lo: u32, hi: u32) -> V {
    if v < lo || v > hi {
        return Err(Invalid::new(
            field,
            format!("must be between {lo} and {hi}, got {v}"),
        ));
    }
    Ok(())
}

fn positive_f(field: &str, v: f64, hi: f64, unit: &str) -> V {
    if !v.is_finite() || v <= 0.0 || v > hi {
        return Err(Invalid::new(
            field,
            format!("must be a number above 0 and at most {hi} {unit}, got {v}"),
        ));
    }
    Ok(())
}

/// Every check of a design point, in the order a reader of the file meets the fields.
pub fn design_point(dp: &DesignPoint) -> V {
    let n = &dp.network;
    range_u("network.rows", n.rows, 1, 4096)?;
    range_u("network.cols", n.cols, 1, 8192)?;
    if (n.rows as u64) * (n.cols as u64) > 1 << 24 {
        return Err(Invalid::new(
            "network.cols",
            format!(
                "rows × cols = {} exceeds 16,777,216 cells",
                n.rows as u64 * n.cols as u64
            ),
        ));
    }
    range_u("network.input_channels", n.input_channels, 1, 4096)?;
    range_u("network.layers", n.layers, 2, 256)?;
    if n.kernel.is_multiple_of(2) || n.kernel == 0 || n.kernel > 31 {
        return Err(Invalid::new(
            "network.kernel",
            format!(
                "must be odd, from 1 to 31 (stride 1, padding (K−1)/2 keeps the size), got {}",
                n.kernel
            ),
        ));
    }
    range_u("network.filters", n.filters, 1, 4096)?;
    range_u("network.classes", n.classes, 2, 256)?;

    let a = &dp.accelerator;
    range_u("accelerator.conv_units", a.conv_units, 1, 4096)?;
    range_u("accelerator.filters_per_unit", a.filters_per_unit, 1, 4096)?;
    range_u(
        "accelerator.pixels_per_cycle",
        a.pixels_per_cycle,
        1,
        n.cols.min(64),
    )?;
    positive_f("accelerator.clock_mhz", a.clock_mhz, 2000.0, "MHz")?;
    range_u("accelerator.data_bits", a.data_bits, 2, 32)?;
    range_u("accelerator.weight_bits", a.weight_bits, 2, 32)?;
    let product = a.data_bits + a.weight_bits;
    if a.accumulator_bits < product || a.accumulator_bits > 64 {
        return Err(Invalid::new(
            "accelerator.accumulator_bits",
            format!(
                "must be at least data_bits + weight_bits = {product} (one product must fit) and at most 64, got {}",
                a.accumulator_bits
            ),
        ));
    }
    if a.weight_storage == Storage::Ddr4 {
        return Err(Invalid::new(
            "accelerator.weight_storage",
            "weights must stay on chip: bram, uram or lutram",
        ));
    }
    if a.line_buffer_storage == Storage::Ddr4 {
        return Err(Invalid::new(
            "accelerator.line_buffer_storage",
            "a line buffer is read every cycle and must be on chip: bram, uram or lutram",
        ));
    }
    let d = &a.ddr4;
    range_u("accelerator.ddr4.channels", d.channels, 1, 16)?;
    positive_f(
        "accelerator.ddr4.channel_gbps",
        d.channel_gbps,
        1000.0,
        "GB/s",
    )?;
    positive_f(
        "accelerator.ddr4.burst_efficiency",
        d.burst_efficiency,
        1.0,
        "(a fraction)",
    )?;

    let t = &dp.target;
    let b = &t.budget_pct;
    for (k, v) in [
        ("lut", b.lut),
        ("ff", b.ff),
        ("dsp", b.dsp),
        ("bram36", b.bram36),
        ("uram", b.uram),
    ] {
        positive_f(&format!("target.budget_pct.{k}"), v, 100.0, "%")?;
    }
    let part = t.part_ref().map_err(|m| Invalid::new("target.part", m))?;
    if part.grade(&t.speed_grade).is_none() {
        return Err(Invalid::new(
            "target.speed_grade",
            format!(
                "{} has no speed grade {:?}; it has {}",
                part.name,
                t.speed_grade,
                part.grade_names().join(", ")
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::config::{DesignPoint, Storage};

    fn err(f: impl FnOnce(&mut DesignPoint)) -> String {
        let mut dp = DesignPoint::paper();
        f(&mut dp);
        dp.validate().unwrap_err().field
    }

    #[test]
    fn each_rule_names_its_field() {
        assert_eq!(err(|d| d.network.kernel = 4), "network.kernel");
        assert_eq!(err(|d| d.network.layers = 0), "network.layers");
        assert_eq!(err(|d| d.network.layers = 1), "network.layers");
        assert_eq!(
            err(|d| d.accelerator.clock_mhz = -5.0),
            "accelerator.clock_mhz"
        );
        assert_eq!(
            err(|d| d.accelerator.clock_mhz = f64::NAN),
            "accelerator.clock_mhz"
        );
        assert_eq!(
            err(|d| d.accelerator.data_bits = 1),
            "accelerator.data_bits"
        );
        assert_eq!(
            err(|d| d.accelerator.weight_bits = 33),
            "accelerator.weight_bits"
        );
        assert_eq!(
            err(|d| d.accelerator.conv_units = 0),
            "accelerator.conv_units"
        );
        assert_eq!(
            err(|d| d.accelerator.accumulator_bits = 20),
            "accelerator.accumulator_bits"
        );
        assert_eq!(
            err(|d| d.accelerator.weight_storage = Storage::Ddr4),
            "accelerator.weight_storage"
        );
        assert_eq!(err(|d| d.target.part = "xc9zz".into()), "target.part");
        assert_eq!(
            err(|d| d.target.speed_grade = "-9".into()),
            "target.speed_grade"
        );
        assert_eq!(
            err(|d| d.target.budget_pct.dsp = 0.0),
            "target.budget_pct.dsp"
        );
        assert_eq!(
            err(|d| d.target.budget_pct.dsp = 120.0),
            "target.budget_pct.dsp"
        );
    }

    #[test]
    fn paper_point_is_valid() {
        DesignPoint::paper().validate().unwrap();
    }
}
