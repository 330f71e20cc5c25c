//! Plain aligned text tables for the terminal.

/// A table of string cells; the first row is the header. Numeric-looking cells align right.
#[derive(Debug, Clone, Default)]
pub struct Table {
    rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Table {
        Table {
            rows: vec![header.into_iter().map(Into::into).collect()],
        }
    }

    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) -> &mut Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self
    }

    pub fn render(&self) -> String {
        let ncol = self.rows.iter().map(|r| r.len()).max().unwrap_or(0);
        let mut widths = vec![0usize; ncol];
        for r in &self.rows {
            for (i, c) in r.iter().enumerate() {
                widths[i] = widths[i].max(c.chars().count());
            }
        }
        let numeric = |s: &str| {
            let t = s
                .trim_end_matches(['%', 'x', ' '])
                .trim_start_matches(['+', '-', '−']);
            !t.is_empty()
                && t.chars()
                    .all(|c| c.is_ascii_digit() || c == ',' || c == '.')
        };
        let mut out = String::new();
        for (ri, r) in self.rows.iter().enumerate() {
            let mut line = String::new();
            for (i, w) in widths.iter().enumerate() {
                let c = r.get(i).map(String::as_str).unwrap_or("");
                let pad = w - c.chars().count();
                if i > 0 {
                    line.push_str("  ");
                }
                if ri > 0 && numeric(c) {
                    line.push_str(&" ".repeat(pad));
                    line.push_str(c);
                } else {
                    line.push_str(c);
                    line.push_str(&" ".repeat(pad));
                }
            }
            out.push_str(line.trim_end());
            out.push('\n');
            if ri == 0 {
                let total: usize = widths.iter().sum::<usize>() + 2 * ncol.saturating_sub(1);
                out.push_str(&"-".repeat(total));
                out.push('\n');
            }
        }
        out
    }
}

/// An integer with thousands separators: 43726 → "43,726".
pub fn thousands(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let neg = v < 0.0;
    let r = v.abs().round() as u64;
    let s = r.to_string();
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    if neg {
        format!("-{out}")
    } else {
        out
    }
}

/// A resource amount: tiles may be half integers.
pub fn amount(v: f64) -> String {
    if v.fract() != 0.0 {
        format!("{}.5", thousands(v.trunc()))
    } else {
        thousands(v)
    }
}

/// A fraction as a percentage with two decimals.
pub fn pct(frac: f64) -> String {
    if frac.is_infinite() {
        "n/a (none on part)".into()
    } else {
        format!("{:.2} %", frac * 100.0)
    }
}

/// A signed relative error in percent.
pub fn error_pct(model: f64, reference: f64) -> String {
    if reference == 0.0 {
        return "n/a".into();
    }
    format!("{:+.1} %", (model / reference - 1.0) * 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(thousands(43726.0), "43,726");
        assert_eq!(thousands(999.0), "999");
        assert_eq!(thousands(1_000_000.0), "1,000,000");
        assert_eq!(amount(1512.5), "1,512.5");
        assert_eq!(pct(0.70046), "70.05 %");
        assert_eq!(error_pct(110.0, 100.0), "+10.0 %");
    }

    #[test]
    fn table_aligns() {
        let mut t = Table::new(["a", "bb"]);
        t.row(["x", "1"]).row(["yyy", "22"]);
        let s = t.render();
        assert_eq!(s, "a    bb\n-------\nx     1\nyyy  22\n");
    }
}
