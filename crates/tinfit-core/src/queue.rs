//! A max-priority queue of triangles keyed by their worst error.
//!
//! An indexed 4-ary heap (delatin's indexed heap, wider): `heap` holds (key, triangle) entries, `pos[t]` where
//! triangle t sits in it (or `ABSENT`). Keys live in the heap entries themselves, so a sift reads
//! contiguous memory rather than chasing triangle ids. Changing a key sifts the triangle in
//! place, so the heap never holds stale entries. Of equal keys, whichever the heap's history
//! puts on top wins: that history is one fixed sequence of operations for given input, so the
//! order of insertions — and the resulting TIN — is deterministic (and thread-count free:
//! threads only scan).

const ABSENT: u32 = u32::MAX;
/// Children per node: a 4-ary heap is half as deep as a binary one, and its four children
/// share a cache line or two (entries are 16 bytes).
const ARITY: usize = 4;

/// Heap capacity (entries) from which a draining heap is shrunk.
const SHRINK_FROM: usize = 1 << 16;

#[derive(Clone, Copy)]
struct Entry {
    key: f64,
    triangle: u32,
    /// What the owner wants back with the triangle (the refinement: the sample to insert);
    /// it fills the entry's padding, so it costs nothing.
    payload: u32,
}

#[derive(Default)]
pub struct Queue {
    heap: Vec<Entry>,
    pos: Vec<u32>,
    /// The most entries the heap held since it was last shrunk.
    most: usize,
}

/// Whether entry `a` must sit above entry `b`.
#[inline(always)]
fn above(a: &Entry, b: &Entry) -> bool {
    a.key > b.key
}

impl Queue {
    /// Moves entry `e` into slot `i` and records where it went.
    #[inline(always)]
    fn place(&mut self, i: usize, e: Entry) {
        self.heap[i] = e;
        self.pos[e.triangle as usize] = i as u32;
    }

    /// Sifts the entry at slot `i` up: parents it beats move down into the hole it leaves,
    /// and it is written once, where it stops.
    fn sift_up(&mut self, mut i: usize) {
        let e = self.heap[i];
        while i > 0 {
            let parent = (i - 1) / ARITY;
            let p = self.heap[parent];
            if !above(&e, &p) {
                break;
            }
            self.place(i, p);
            i = parent;
        }
        self.place(i, e);
    }

    /// Sifts the entry at slot `i` down, the same way.
    fn sift_down(&mut self, mut i: usize) {
        let e = self.heap[i];
        let n = self.heap.len();
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let best = if first + ARITY <= n {
                // A full node: a tournament of selects, no data-dependent branch (the winner
                // is unpredictable, and a mispredict costs more than the four compares).
                let c = &self.heap[first..first + ARITY];
                let left = if above(&c[1], &c[0]) { 1 } else { 0 };
                let right = if above(&c[3], &c[2]) { 3 } else { 2 };
                if above(&c[right], &c[left]) {
                    right
                } else {
                    left
                }
            } else {
                let children = &self.heap[first..n];
                let mut best = 0;
                for (c, entry) in children.iter().enumerate().skip(1) {
                    if above(entry, &children[best]) {
                        best = c;
                    }
                }
                best
            };
            let child = self.heap[first + best];
            if !above(&child, &e) {
                break;
            }
            self.place(i, child);
            i = first + best;
        }
        self.place(i, e);
    }

    fn remove(&mut self, t: u32) {
        let i = self.pos[t as usize] as usize;
        let last = self.heap.len() - 1;
        let moved = self.heap[last];
        self.heap.pop();
        self.pos[t as usize] = ABSENT;
        if i != last {
            self.place(i, moved);
        }
        if i < self.heap.len() {
            self.sift_down(i);
            self.sift_up(i);
        }
        // The heap peaks mid-refinement and drains while the mesh keeps growing: give its
        // memory back (a realloc that shrinks unmaps the tail), or the mesh's peak adds to
        // it. Measured from the most entries held since the last shrink, not from the
        // capacity, so that a growth never triggers a shrink: a quarter must drain first.
        let len = self.heap.len();
        if self.heap.capacity() >= SHRINK_FROM && len < self.most - self.most / 4 {
            self.heap.shrink_to(len + len / 8);
            self.most = len;
        }
    }

    /// Sets triangle `t`'s key; a key not above `floor` takes `t` out of the queue (it can
    /// never be picked).
    /// The `payload` comes back with the triangle from [`Queue::peek`].
    pub fn set(&mut self, t: u32, key: f64, floor: f64, payload: u32) {
        let ti = t as usize;
        if ti >= self.pos.len() {
            self.pos.resize(ti + 1, ABSENT);
        }
        let present = self.pos[ti] != ABSENT;
        // Negated on purpose: a NaN key is not above the floor either.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(key > floor) {
            if present {
                self.remove(t);
            }
            return;
        }
        if present {
            let i = self.pos[ti] as usize;
            let old = self.heap[i].key;
            self.heap[i].key = key;
            self.heap[i].payload = payload;
            if key > old {
                self.sift_up(i);
            } else {
                self.sift_down(i);
            }
        } else {
            self.heap.push(Entry { key, triangle: t, payload });
            let i = self.heap.len() - 1;
            self.most = self.most.max(i + 1);
            self.pos[ti] = i as u32;
            self.sift_up(i);
        }
    }

    /// The top triangle, its key and its payload.
    pub fn peek(&self) -> Option<(u32, f64, u32)> {
        self.heap.first().map(|e| (e.triangle, e.key, e.payload))
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_update_in_place_and_passing_keys_leave() {
        let mut q = Queue::default();
        q.set(3, 5.0, 0.0, 0);
        q.set(1, 5.0, 0.0, 0);
        q.set(2, 9.0, 0.0, 0);
        assert_eq!(q.peek(), Some((2, 9.0, 0)));
        q.set(2, 1.0, 0.0, 0);
        let (top, key, _) = q.peek().unwrap();
        assert!(key == 5.0 && (top == 1 || top == 3));
        q.set(top, 0.0, 0.5, 0);
        assert_eq!(q.peek(), Some((4 - top, 5.0, 0)));
        assert_eq!(q.len(), 2);
    }

    #[test]
    fn a_draining_heap_gives_its_memory_back_and_stays_right() {
        let n = 4 * SHRINK_FROM as u32;
        let mut q = Queue::default();
        let key = |t: u32| (t.wrapping_mul(2654435761) % 1_000_003) as f64 + 1.0;
        for t in 0..n {
            q.set(t, key(t), 0.0, t);
        }
        let full = q.heap.capacity();
        // Drain all but the last 1000 triangles, checking the top on the way.
        for t in 0..n - 1000 {
            q.set(t, 0.0, 0.5, 0);
            if t % 4096 == 0 {
                let best = (t + 1..n).map(key).fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(q.peek().map(|(_, k, _)| k), Some(best), "after {t}");
            }
        }
        assert_eq!(q.len(), 1000);
        // (Shrinking stops below SHRINK_FROM.)
        assert!(q.heap.capacity() < SHRINK_FROM && full >= 4 * SHRINK_FROM, "capacity {} of {full}", q.heap.capacity());
        let best = (n - 1000..n).map(key).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(q.peek().map(|(_, k, _)| k), Some(best));
    }

    #[test]
    fn matches_a_sorted_reference() {
        let mut q = Queue::default();
        let mut keys = vec![f64::NEG_INFINITY; 200];
        let mut s = 7u64;
        for step in 0..5000 {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let t = (s >> 40) as usize % 200;
            let k = ((s >> 20) % 1000) as f64 - 100.0;
            q.set(t as u32, k, 0.0, t as u32);
            keys[t] = if k > 0.0 { k } else { f64::NEG_INFINITY };
            let best = (0..200).filter(|&i| keys[i] > 0.0).map(|i| keys[i]).max_by(f64::total_cmp);
            assert_eq!(
                q.peek().map(|(t, k, p)| {
                    assert_eq!(p, t);
                    assert_eq!(k, keys[t as usize]);
                    k
                }),
                best,
                "step {step}"
            );
        }
    }
}
