//! Clusters: the connected components of the contact graph (union–find),
//! numbered 1, 2, … in the order of their first cell, every cell in one (a
//! single cell is a cluster of one, a "particle" in the sense of Chien and
//! Jan's original index); a cell is aggregated when it has a contact.

/// Cluster number of each of `n` cells, and whether each has a contact,
/// from the contacting pairs (0-based cell indices).
pub(crate) fn clusters(n: usize, contacts: &[[usize; 2]]) -> (Vec<usize>, Vec<bool>) {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut aggregated = vec![false; n];
    for &[a, b] in contacts {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        parent[ra.max(rb)] = ra.min(rb);
        aggregated[a] = true;
        aggregated[b] = true;
    }
    let mut number = vec![0usize; n];
    let mut next = 0;
    let mut cluster = vec![0usize; n];
    for i in 0..n {
        let r = find(&mut parent, i);
        if number[r] == 0 {
            next += 1;
            number[r] = next;
        }
        cluster[i] = number[r];
    }
    (cluster, aggregated)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chains_and_singles() {
        // 0–1–2 a chain, 3 alone, 4–5 a pair joined in reverse order.
        let (c, a) = clusters(6, &[[1, 2], [0, 1], [5, 4]]);
        assert_eq!(c, vec![1, 1, 1, 2, 3, 3]);
        assert_eq!(a, vec![true, true, true, false, true, true]);
    }
}
