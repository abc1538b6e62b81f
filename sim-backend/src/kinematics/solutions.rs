//! A fixed-capacity buffer of inverse-kinematics solutions.

use crate::{Joints, NUM_JOINTS};

/// Up to [`IkSolutions::CAPACITY`] joint solutions of one pose, stored inline
/// (no allocation). Filled by [`crate::Kinematics::inverse_all`].
///
/// The branch of the solution at index `i` is given by its bits: bit 2 is the
/// shoulder (0: J1 points the arm at the wrist centre, 1: J1 turned half a turn and
/// the arm reaches back over its own base), bit 1 the elbow (0: elbow up, 1: elbow
/// down) and bit 0 the wrist (0: J5 ≥ 0, 1: J5 ≤ 0, the "flipped" wrist). The index
/// only means that when all eight solutions are present, as they are for any
/// reachable pose; see [`IkBranch`].
///
/// The fields are public for plain access; only the first `len` entries of
/// `solutions` are meaningful (equality compares only those), and the accessors
/// stay safe whatever `len` holds.
#[derive(Debug, Clone, Copy)]
pub struct IkSolutions {
    /// Storage; entries from `len` on are stale.
    pub solutions: [Joints; IkSolutions::CAPACITY],
    /// Number of solutions held (at most [`IkSolutions::CAPACITY`]).
    pub len: usize,
}

impl PartialEq for IkSolutions {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl Default for IkSolutions {
    fn default() -> Self {
        Self::new()
    }
}

impl IkSolutions {
    /// Most solutions a pose of a six-axis arm with a spherical wrist has here:
    /// 2 shoulders × 2 elbows × 2 wrists.
    pub const CAPACITY: usize = 8;

    /// An empty buffer.
    pub const fn new() -> Self {
        Self {
            solutions: [[0.0; NUM_JOINTS]; Self::CAPACITY],
            len: 0,
        }
    }

    /// Number of solutions held.
    pub fn len(&self) -> usize {
        self.as_slice().len()
    }

    /// True when no solution is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The solutions held, in branch order.
    pub fn as_slice(&self) -> &[Joints] {
        self.solutions.get(..self.len).unwrap_or(&[])
    }

    /// Iterator over the solutions held.
    pub fn iter(&self) -> core::slice::Iter<'_, Joints> {
        self.as_slice().iter()
    }

    /// Solution `index`, if held.
    pub fn get(&self, index: usize) -> Option<&Joints> {
        self.as_slice().get(index)
    }

    /// Removes every solution.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends a solution; ignored when the buffer is full.
    pub(crate) fn push(&mut self, q: Joints) {
        if let Some(slot) = self.solutions.get_mut(self.len) {
            *slot = q;
            self.len += 1;
        }
    }
}

impl<'a> IntoIterator for &'a IkSolutions {
    type Item = &'a Joints;
    type IntoIter = core::slice::Iter<'a, Joints>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// The configuration branch of an IK solution (see [`IkSolutions`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct IkBranch {
    /// J1 turned half a turn from pointing at the wrist centre (the arm reaches
    /// back over its base).
    pub shoulder_back: bool,
    /// Elbow below the line from shoulder to wrist centre.
    pub elbow_down: bool,
    /// Wrist flipped (J5 ≤ 0).
    pub wrist_flipped: bool,
}

impl IkBranch {
    /// The branch of the solution at `index` of a full [`IkSolutions`].
    pub const fn from_index(index: usize) -> Self {
        Self {
            shoulder_back: index & 4 != 0,
            elbow_down: index & 2 != 0,
            wrist_flipped: index & 1 != 0,
        }
    }

    /// The index of this branch in a full [`IkSolutions`].
    pub const fn index(self) -> usize {
        (self.shoulder_back as usize) << 2
            | (self.elbow_down as usize) << 1
            | self.wrist_flipped as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_beyond_capacity_is_ignored() {
        let mut s = IkSolutions::new();
        for k in 0..12 {
            s.push([k as f64; 6]);
        }
        assert_eq!(s.len(), IkSolutions::CAPACITY);
        assert_eq!(s.get(7), Some(&[7.0; 6]));
        assert_eq!(s.get(8), None);
        s.clear();
        assert!(s.is_empty());
        assert_eq!(s.as_slice().len(), 0);
        assert_eq!(s, IkSolutions::new());
        s.len = 99;
        assert_eq!(s.len(), 0);
        assert!(s.iter().next().is_none());
    }

    #[test]
    fn branch_index_round_trip() {
        for i in 0..8 {
            assert_eq!(IkBranch::from_index(i).index(), i);
        }
    }
}
