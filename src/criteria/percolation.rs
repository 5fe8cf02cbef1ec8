//! Percolation of the strong-force network (paper §2.6, Bi et al.; criteria spec,
//! "Percolation").
//!
//! Owns: for one threshold multiple k, the largest cluster of strong contacts
//! (`|f^c| ≥ k ⟨|f^c|⟩`), whether it wraps the periodic cell along each cell vector, and its
//! percolation indices `min(1, ξ_i / L_i)`. May not touch: the record.
//!
//! Wrapping is detected topologically, not from extents: the cluster is walked from one
//! particle carrying the periodic image shift along each edge, so every particle gets an
//! unwrapped image `o_p`; an edge that closes a cycle with `o_i + image − o_j ≠ 0` has a net
//! image shift, and the cluster wraps along every cell vector where that shift is non-zero.
//! Every cycle's shift is an integer combination of those of the non-tree edges, so checking
//! every edge is complete. Extents are measured in fractional coordinates `s = H⁻¹ x`, so a
//! tilted (sheared) cell is handled: a sphere of radius r spans `± r |row_k(H⁻¹)|` along s_k.
//! Cost: union–find `O(N_c α(N))`, then one walk of the chosen cluster `O(N_c)`.

use crate::criteria::series::Percolation;
use crate::engine::record::Record;
use crate::math::{Image, Matrix};

/// Column stem of a threshold k with the decimal point written `p`: `k1`, `k1p5`, `k2p2`
/// (so the columns are `perc_k1_x`, `perc_k2p2_wrap_z`, …).
pub fn column_stem(k: f64) -> String {
    format!("k{}", k).replace('.', "p")
}

/// Disjoint-set forest with union by size and path halving.
struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    fn union(&mut self, a: u32, b: u32) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra as usize] < self.size[rb as usize] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb as usize] = ra;
        self.size[ra as usize] += self.size[rb as usize];
    }
}

/// `|f^c|` of every contact, in record order: computed once per record and shared by all k.
pub fn contact_force_norms(rec: &Record) -> Vec<f64> {
    rec.contacts.iter().map(|c| c.force.norm()).collect()
}

/// Percolation indices and wrap flags of the largest strong-force cluster for threshold `k`.
///
/// The mean `⟨|f^c|⟩` runs over all contacts. NOTE: a contact is strong when
/// `|f^c| ≥ k ⟨|f^c|⟩ (1 − 1e-9)`: the relative guard keeps contacts whose force equals the
/// mean exactly (a uniform network at k = 1) strong despite round-off in the mean. The largest
/// cluster has most particles; ties go to most strong contacts, then to the lowest particle id.
/// With no strong contact all indices are 0 and nothing wraps. `cell_inverse` is `H⁻¹`,
/// `force_norms` the [`contact_force_norms`] of the record.
pub fn percolation(
    rec: &Record,
    cell_inverse: &Matrix,
    force_norms: &[f64],
    k: f64,
) -> Percolation {
    let none = Percolation {
        k,
        index: [0.0; 3],
        wraps: [false; 3],
    };
    let contacts = &rec.contacts;
    if contacts.is_empty() {
        return none;
    }
    let mean = force_norms.iter().sum::<f64>() / contacts.len() as f64;
    let threshold = k * mean * (1.0 - 1e-9);
    let strong: Vec<usize> = (0..contacts.len())
        .filter(|&c| force_norms[c] >= threshold)
        .collect();
    if strong.is_empty() || mean.is_nan() || mean <= 0.0 {
        return none;
    }

    let n = rec.positions.len();
    let mut uf = UnionFind::new(n);
    for &c in &strong {
        uf.union(contacts[c].i, contacts[c].j);
    }
    // Per root: (particles, strong contacts, lowest id). Particles are counted once each.
    let mut in_network = vec![false; n];
    for &c in &strong {
        in_network[contacts[c].i as usize] = true;
        in_network[contacts[c].j as usize] = true;
    }
    let mut particles = vec![0u32; n];
    let mut edges = vec![0u32; n];
    let mut lowest = vec![u32::MAX; n];
    for (p, &inside) in in_network.iter().enumerate() {
        if inside {
            let r = uf.find(p as u32) as usize;
            particles[r] += 1;
            lowest[r] = lowest[r].min(p as u32);
        }
    }
    for &c in &strong {
        let r = uf.find(contacts[c].i) as usize;
        edges[r] += 1;
    }
    let mut best: Option<usize> = None;
    for r in 0..n {
        if particles[r] == 0 {
            continue;
        }
        best = Some(match best {
            None => r,
            Some(b) => {
                let key_r = (particles[r], edges[r], std::cmp::Reverse(lowest[r]));
                let key_b = (particles[b], edges[b], std::cmp::Reverse(lowest[b]));
                if key_r > key_b {
                    r
                } else {
                    b
                }
            }
        });
    }
    let Some(root) = best else { return none };

    // Adjacency (CSR) of the chosen cluster's strong contacts; each edge stored from both ends
    // with the image shift seen from that end.
    let cluster_edges: Vec<usize> = strong
        .iter()
        .copied()
        .filter(|&c| uf.find(contacts[c].i) as usize == root)
        .collect();
    let mut start = vec![0usize; n + 1];
    for &c in &cluster_edges {
        start[contacts[c].i as usize + 1] += 1;
        start[contacts[c].j as usize + 1] += 1;
    }
    for p in 0..n {
        start[p + 1] += start[p];
    }
    let mut fill = start.clone();
    let mut adjacency: Vec<(u32, Image)> = vec![(0, [0; 3]); start[n]];
    for &c in &cluster_edges {
        let (i, j, im) = (contacts[c].i, contacts[c].j, contacts[c].image);
        adjacency[fill[i as usize]] = (j, im);
        fill[i as usize] += 1;
        adjacency[fill[j as usize]] = (i, [-im[0], -im[1], -im[2]]);
        fill[j as usize] += 1;
    }

    // Walk from the lowest id, carrying image shifts.
    let mut offset: Vec<Option<Image>> = vec![None; n];
    let mut wraps = [false; 3];
    let origin = lowest[root] as usize;
    offset[origin] = Some([0; 3]);
    let mut stack = vec![origin];
    let mut members = Vec::with_capacity(particles[root] as usize);
    while let Some(p) = stack.pop() {
        members.push(p);
        let op = offset[p].expect("visited particles have an offset");
        for &(q, im) in &adjacency[start[p]..start[p + 1]] {
            let target = [op[0] + im[0], op[1] + im[1], op[2] + im[2]];
            match offset[q as usize] {
                None => {
                    offset[q as usize] = Some(target);
                    stack.push(q as usize);
                }
                Some(oq) => {
                    for d in 0..3 {
                        if oq[d] != target[d] {
                            wraps[d] = true;
                        }
                    }
                }
            }
        }
    }

    // Extents in fractional coordinates of the unwrapped cluster, radii included.
    let row_norm = [
        cell_inverse.row(0).norm(),
        cell_inverse.row(1).norm(),
        cell_inverse.row(2).norm(),
    ];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &p in &members {
        let s = cell_inverse * rec.positions[p];
        let o = offset[p].expect("members are visited");
        for d in 0..3 {
            let centre = s[d] + o[d] as f64;
            let half = rec.radii[p] * row_norm[d];
            lo[d] = lo[d].min(centre - half);
            hi[d] = hi[d].max(centre + half);
        }
    }
    let mut index = [0.0; 3];
    for d in 0..3 {
        index[d] = if wraps[d] {
            1.0
        } else {
            (hi[d] - lo[d]).min(1.0)
        };
    }
    Percolation { k, index, wraps }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::criteria::testing::{build_record, Config};
    use crate::engine::record::ContactRecord;
    use crate::math::Vector;

    #[test]
    fn a_sphere_touching_its_own_image_wraps() {
        // One sphere whose image along y touches it: the contact (0, 0, [0, 1, 0]) is a cycle
        // of the cluster with net shift (0, 1, 0), so the cluster wraps along y only; along x
        // and z it spans 2r of the 10 r cell.
        let r = 1e-3;
        let cell = Matrix::identity() * (10.0 * r);
        let mut rec = build_record(&Config::new(cell, vec![Vector::repeat(5.0 * r)], vec![r]));
        assert!(rec.contacts.is_empty());
        let branch = Vector::new(0.0, 1.9 * r, 0.0);
        rec.contacts.push(ContactRecord {
            i: 0,
            j: 0,
            image: [0, 1, 0],
            branch,
            overlap_m: 0.1 * r,
            normal_force_n: 10.0,
            tangential_force: Vector::zeros(),
            force: branch.normalize() * 10.0,
            sliding: false,
        });
        let inv = cell.try_inverse().unwrap();
        let p = percolation(&rec, &inv, &contact_force_norms(&rec), 1.0);
        assert_eq!(p.wraps, [false, true, false]);
        assert_eq!(p.index[1], 1.0);
        assert!((p.index[0] - 0.2).abs() < 1e-12);
        assert!((p.index[2] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn column_stems() {
        assert_eq!(column_stem(1.0), "k1");
        assert_eq!(column_stem(1.5), "k1p5");
        assert_eq!(column_stem(2.2), "k2p2");
    }
}
