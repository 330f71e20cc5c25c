//! The built-in parts. Capacities are the product tables' figures; clock limits are
//! the switching-characteristics tables' FMAX for the DSP48 (all registers) and the block
//! RAM (no ECC, output register), per speed grade:
//! DS187/DS191 (Zynq-7000), DS183 (Virtex-7), DS892/DS893 (Kintex/Virtex UltraScale),
//! DS922/DS923/DS925 (Kintex/Virtex/Zynq UltraScale+). Check a critical design against
//! the current datasheet; a custom part overrides any of it.

use super::{Family, PartSpec, SpeedGrade};

/// (grade, DSP fmax, BRAM fmax, URAM fmax) rows of one family.
type GradeRow = (&'static str, f64, f64, Option<f64>);

/// Artix-7 fabric (Zynq-7010/7020): DSP48E1 and RAMB36E1.
const ARTIX7_FABRIC: &[GradeRow] = &[
    ("-3", 628.0, 509.0, None),
    ("-2", 551.0, 461.0, None),
    ("-1", 464.0, 388.0, None),
];
/// Kintex-7 / Virtex-7 fabric (Zynq-7045, Virtex-7).
const KINTEX7_FABRIC: &[GradeRow] = &[
    ("-3", 741.0, 601.0, None),
    ("-2", 650.0, 543.0, None),
    ("-1", 550.0, 458.0, None),
];
/// UltraScale (20 nm): DSP48E2 and RAMB36E2.
const ULTRASCALE: &[GradeRow] = &[
    ("-3", 741.0, 660.0, None),
    ("-2", 661.0, 585.0, None),
    ("-1", 556.0, 525.0, None),
];
/// UltraScale+ (16 nm): DSP48E2, RAMB36E2 and URAM288.
const ULTRASCALE_PLUS: &[GradeRow] = &[
    ("-3", 891.0, 825.0, Some(650.0)),
    ("-2", 775.0, 737.0, Some(575.0)),
    ("-1", 645.0, 645.0, Some(500.0)),
];

#[allow(clippy::too_many_arguments)]
fn part(
    name: &str,
    family: Family,
    lut: u64,
    ff: u64,
    dsp: u64,
    bram36: u64,
    uram: u64,
    grades: &[GradeRow],
    offered: &[&str],
) -> PartSpec {
    let speed_grades = grades
        .iter()
        .filter(|g| offered.contains(&g.0))
        .map(
            |&(grade, dsp_fmax_mhz, bram_fmax_mhz, uram_fmax_mhz)| SpeedGrade {
                grade: grade.into(),
                dsp_fmax_mhz,
                bram_fmax_mhz,
                uram_fmax_mhz: if uram > 0 { uram_fmax_mhz } else { None },
            },
        )
        .collect();
    PartSpec {
        name: name.into(),
        family,
        lut,
        ff,
        dsp,
        bram36,
        uram,
        speed_grades,
    }
}

const ALL3: &[&str] = &["-3", "-2", "-1"];
const G21: &[&str] = &["-2", "-1"];
const G2: &[&str] = &["-2"];

/// Every part the tool knows, in the order `devices` lists them (built once).
pub fn builtin() -> &'static [PartSpec] {
    static PARTS: std::sync::OnceLock<Vec<PartSpec>> = std::sync::OnceLock::new();
    PARTS.get_or_init(parts)
}

fn parts() -> Vec<PartSpec> {
    use Family::*;
    vec![
        part(
            "XC7Z020",
            Zynq7000,
            53_200,
            106_400,
            220,
            140,
            0,
            ARTIX7_FABRIC,
            ALL3,
        ),
        part(
            "XC7Z045",
            Zynq7000,
            218_600,
            437_200,
            900,
            545,
            0,
            KINTEX7_FABRIC,
            ALL3,
        ),
        part(
            "XC7VX690T",
            Virtex7,
            433_200,
            866_400,
            3_600,
            1_470,
            0,
            KINTEX7_FABRIC,
            ALL3,
        ),
        part(
            "XCKU040",
            KintexUltrascale,
            242_400,
            484_800,
            1_920,
            600,
            0,
            ULTRASCALE,
            ALL3,
        ),
        part(
            "XCKU060",
            KintexUltrascale,
            331_680,
            663_360,
            2_760,
            1_080,
            0,
            ULTRASCALE,
            ALL3,
        ),
        // The paper's part. Its Table II prints 2,688 available BRAM tiles, but its own
        // 70.05 % is 1513 / 2160: the datasheet's 2,160 RAMB36 is the right figure.
        part(
            "XCKU115",
            KintexUltrascale,
            663_360,
            1_326_720,
            5_520,
            2_160,
            0,
            ULTRASCALE,
            G21,
        ),
        part(
            "XCVU095",
            VirtexUltrascale,
            537_600,
            1_075_200,
            768,
            1_728,
            0,
            ULTRASCALE,
            ALL3,
        ),
        part(
            "XCKU5P",
            KintexUltrascalePlus,
            216_960,
            433_920,
            1_824,
            480,
            64,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCKU15P",
            KintexUltrascalePlus,
            522_720,
            1_045_440,
            1_968,
            984,
            128,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCVU9P",
            VirtexUltrascalePlus,
            1_182_240,
            2_364_480,
            6_840,
            2_160,
            960,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCVU13P",
            VirtexUltrascalePlus,
            1_728_000,
            3_456_000,
            12_288,
            2_688,
            1_280,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCZU3EG",
            ZynqUltrascalePlus,
            70_560,
            141_120,
            360,
            216,
            0,
            ULTRASCALE_PLUS,
            G21,
        ),
        part(
            "XCZU7EV",
            ZynqUltrascalePlus,
            230_400,
            460_800,
            1_728,
            312,
            96,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCZU9EG",
            ZynqUltrascalePlus,
            274_080,
            548_160,
            2_520,
            912,
            0,
            ULTRASCALE_PLUS,
            ALL3,
        ),
        part(
            "XCU250",
            AlveoUltrascalePlus,
            1_728_000,
            3_456_000,
            12_288,
            2_688,
            1_280,
            ULTRASCALE_PLUS,
            G2,
        ),
        part(
            "XCU280",
            AlveoUltrascalePlus,
            1_303_680,
            2_607_360,
            9_024,
            2_016,
            960,
            ULTRASCALE_PLUS,
            G2,
        ),
    ]
}
