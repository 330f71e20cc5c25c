//! The sweep's cartesian product: a point's index ↔ the value chosen on each axis.
//! The first axis varies slowest, as nested loops written in file order.

use super::spec::SweepSpec;

/// Value index per axis for point `index` (mixed radix, last axis fastest).
pub fn decode(spec: &SweepSpec, index: u64) -> impl Iterator<Item = usize> + '_ {
    let mut rest = index;
    let mut digits = [0usize; 32];
    let n = spec.axes.len();
    for (i, a) in spec.axes.iter().enumerate().rev() {
        let r = a.values.len() as u64;
        digits[i] = (rest % r) as usize;
        rest /= r;
    }
    (0..n).map(move |i| digits[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn decode_is_nested_loops() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let src =
            "base = \"paper_xcku115.toml\"\n[axes]\nkernel = [3, 5]\nconv_units = [8, 16, 32]\n";
        let s = SweepSpec::parse(src, "t.toml", &dir).unwrap();
        let all: Vec<Vec<usize>> = (0..6).map(|i| decode(&s, i).collect()).collect();
        assert_eq!(
            all,
            vec![
                vec![0, 0],
                vec![0, 1],
                vec![0, 2],
                vec![1, 0],
                vec![1, 1],
                vec![1, 2]
            ]
        );
    }
}
