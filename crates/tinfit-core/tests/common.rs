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

/// A seeded heightfield of six sinusoids (frequencies below `freq`, amplitudes `amp.0` to
/// `amp.0 + amp.1`) plus a ridge along the diagonal (`ridge` high, `width` wide): smooth enough
/// for big triangles, rough enough to refine.
pub fn sinusoids(w: usize, h: usize, seed: u64, freq: f64, amp: (f64, f64), ridge: f64, width: f64) -> Vec<f32> {
    let mut s = seed;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let waves: Vec<(f64, f64, f64, f64)> = (0..6).map(|_| (rnd() * freq, rnd() * freq, rnd() * 6.0, amp.0 + rnd() * amp.1)).collect();
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let z: f64 = waves.iter().map(|&(fx, fy, ph, a)| a * (fx * x + fy * y + ph).sin()).sum();
            (z + ridge * (-(x - y).abs() / width).exp()) as f32
        })
        .collect()
}
