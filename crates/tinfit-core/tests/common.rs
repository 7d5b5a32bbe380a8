//! Shared fixtures of the core's integration tests: a seeded generator and point sets.
#![allow(dead_code)]

/// SplitMix64: tiny, seeded, good enough for test fixtures.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub fn uniform(n: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut r = Rng(seed);
    (0..n).map(|_| [r.uniform(), r.uniform()]).collect()
}

pub fn grid(w: usize, h: usize) -> Vec<[f64; 2]> {
    (0..h).flat_map(|y| (0..w).map(move |x| [x as f64, y as f64])).collect()
}

pub fn circle(n: usize, r: f64) -> Vec<[f64; 2]> {
    // Integer points on x² + y² = r² where they exist would be exact; here, scaled Pythagorean
    // triples keep the set exactly cocircular.
    let triples = [(3.0, 4.0), (4.0, 3.0), (0.0, 5.0), (5.0, 0.0)];
    let mut pts = Vec::new();
    for (a, b) in triples {
        for (sa, sb) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
            let q = [sa * a * r + 0.0, sb * b * r + 0.0];
            if !pts.contains(&q) {
                pts.push(q);
            }
        }
    }
    pts.truncate(n.max(3));
    pts
}
