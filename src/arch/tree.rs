//! Pipelined binary adder trees: the order of additions and the width of every stage,
//! which the datapath follows bit for bit and the estimator prices.

use serde::Serialize;

/// One register stage of a tree.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TreeStage {
    /// Two-input adders in this stage (per tree instance).
    pub adders: u32,
    /// Values leaving the stage: adders plus an odd one passed through a register.
    pub outputs: u32,
    /// Bit width of every value leaving the stage: one bit of growth per stage, capped
    /// at the accumulator width (where `overflow` then applies).
    pub width: u32,
}

/// A balanced tree: stage s adds neighbours (2i, 2i+1) of stage s−1; an odd last value
/// passes to the next stage unchanged. Depth is ceil(log2 inputs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdderTree {
    pub inputs: u32,
    /// Identical trees in the engine.
    pub instances: u64,
    pub input_width: u32,
    pub stages: Vec<TreeStage>,
}

impl AdderTree {
    pub fn new(inputs: u32, instances: u64, input_width: u32, cap: u32) -> AdderTree {
        let mut n = inputs.max(1);
        // ceil(log2 n) stages: sized once (a sweep builds millions of plans).
        let mut stages = Vec::with_capacity((u32::BITS - (n - 1).leading_zeros()) as usize);
        let mut w = input_width.min(cap);
        while n > 1 {
            w = (w + 1).min(cap);
            stages.push(TreeStage {
                adders: n / 2,
                outputs: n.div_ceil(2),
                width: w,
            });
            n = n.div_ceil(2);
        }
        AdderTree {
            inputs,
            instances,
            input_width: input_width.min(cap),
            stages,
        }
    }

    /// Register stages (ceil(log2 inputs)).
    pub fn depth(&self) -> u32 {
        self.stages.len() as u32
    }

    /// Width of the tree's result.
    pub fn output_width(&self) -> u32 {
        self.stages.last().map_or(self.input_width, |s| s.width)
    }

    /// Two-input adders in one instance (inputs − 1).
    pub fn adders(&self) -> u32 {
        self.stages.iter().map(|s| s.adders).sum()
    }

    /// Whether no stage is capped: every sum is exact and `overflow` can never act.
    pub fn is_exact(&self) -> bool {
        let mut w = self.input_width;
        self.stages.iter().all(|s| {
            w += 1;
            s.width == w
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_of_25() {
        let t = AdderTree::new(25, 1, 32, 48);
        let adders: Vec<u32> = t.stages.iter().map(|s| s.adders).collect();
        assert_eq!(adders, vec![12, 6, 3, 2, 1]);
        assert_eq!(t.adders(), 24);
        assert_eq!(t.depth(), 5);
        assert_eq!(t.output_width(), 37);
        assert!(t.is_exact());
    }

    #[test]
    fn capped_tree_is_not_exact() {
        let t = AdderTree::new(64, 1, 40, 44);
        assert_eq!(t.output_width(), 44);
        assert!(!t.is_exact());
    }

    #[test]
    fn single_input_has_no_stages() {
        let t = AdderTree::new(1, 1, 32, 48);
        assert_eq!(t.depth(), 0);
        assert_eq!(t.adders(), 0);
        assert_eq!(t.output_width(), 32);
    }
}
