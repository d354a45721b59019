//! A static tree of axis-aligned boxes over the triangles, for the pairs whose boxes overlap.

use glam::DVec3;

/// Triangles a leaf holds at most.
const LEAF: usize = 8;

struct Node {
    lo: DVec3,
    hi: DVec3,
    /// A leaf: its first entry in `order` and how many; an inner node: its children's indices
    /// (`first`, `first + 1`) and a count of zero.
    first: u32,
    count: u32,
}

/// Boxes split at the median of their centres along the longest axis, top down.
pub(crate) struct BoxTree {
    nodes: Vec<Node>,
    order: Vec<u32>,
    boxes: Vec<(DVec3, DVec3)>,
}

impl BoxTree {
    pub(crate) fn new(boxes: Vec<(DVec3, DVec3)>) -> BoxTree {
        let mut tree = BoxTree { nodes: Vec::new(), order: (0..boxes.len() as u32).collect(), boxes };
        if tree.boxes.is_empty() {
            return tree;
        }
        tree.nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, first: 0, count: 0 });
        let mut stack = vec![(0usize, 0usize, tree.order.len())];
        while let Some((node, start, end)) = stack.pop() {
            let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            let (mut clo, mut chi) = (lo, hi);
            for &i in &tree.order[start..end] {
                let (a, b) = tree.boxes[i as usize];
                lo = lo.min(a);
                hi = hi.max(b);
                let c = 0.5 * (a + b);
                clo = clo.min(c);
                chi = chi.max(c);
            }
            tree.nodes[node].lo = lo;
            tree.nodes[node].hi = hi;
            let extent = chi - clo;
            if end - start <= LEAF || extent.max_element() <= 0.0 {
                tree.nodes[node].first = start as u32;
                tree.nodes[node].count = (end - start) as u32;
                continue;
            }
            let axis = if extent.x >= extent.y && extent.x >= extent.z { 0 } else if extent.y >= extent.z { 1 } else { 2 };
            let mid = (start + end) / 2;
            let boxes = &tree.boxes;
            tree.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                let ca = boxes[a as usize].0[axis] + boxes[a as usize].1[axis];
                let cb = boxes[b as usize].0[axis] + boxes[b as usize].1[axis];
                ca.total_cmp(&cb)
            });
            let first = tree.nodes.len();
            tree.nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, first: 0, count: 0 });
            tree.nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, first: 0, count: 0 });
            tree.nodes[node].first = first as u32;
            stack.push((first, start, mid));
            stack.push((first + 1, mid, end));
        }
        tree
    }

    /// Calls `f` with every box index whose box overlaps `[lo, hi]` (touching counts).
    pub(crate) fn overlapping(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if node.lo.cmpgt(hi).any() || node.hi.cmplt(lo).any() {
                continue;
            }
            if node.count > 0 {
                for &i in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let (a, b) = self.boxes[i as usize];
                    if !(a.cmpgt(hi).any() || b.cmplt(lo).any()) {
                        f(i);
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_overlapping_boxes() {
        let boxes: Vec<(DVec3, DVec3)> = (0..200).map(|i| {
            let x = (i * 37 % 101) as f64;
            let y = (i * 17 % 53) as f64;
            (DVec3::new(x, y, 0.0), DVec3::new(x + 3.0, y + 2.0, 1.0))
        }).collect();
        let tree = BoxTree::new(boxes.clone());
        let (lo, hi) = (DVec3::new(20.0, 10.0, 0.5), DVec3::new(40.0, 30.0, 0.6));
        let mut found = Vec::new();
        tree.overlapping(lo, hi, |i| found.push(i));
        found.sort();
        let expected: Vec<u32> = (0..200u32).filter(|&i| {
            let (a, b) = boxes[i as usize];
            !(a.cmpgt(hi).any() || b.cmplt(lo).any())
        }).collect();
        assert_eq!(found, expected);
    }
}
