use std::time::Instant;
use tinfit_core::landforms::*;
fn read_f64(p: &str) -> Vec<f64> {
    std::fs::read(p).unwrap().chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}
fn main() {
    let d = "/tmp/lf/data/fbm1025";
    let g = Grid::new(1025, 1025).unwrap();
    let f = read_f64(&format!("{d}.f"));
    let valid: Vec<bool> = std::fs::read(format!("{d}.v")).unwrap().iter().map(|&b| b != 0).collect();
    let (up, _) = flow::trees(&f, &valid, g);
    let (mut b1, mut b2) = (1e9f64, 1e9f64);
    for _ in 0..20 {
        let t = Instant::now();
        let x = flow::basins(&up, &valid).unwrap();
        b1 = b1.min(t.elapsed().as_secs_f64());
        std::hint::black_box(x);
        let t = Instant::now();
        let x = flow::accumulation(&up, &valid).unwrap();
        b2 = b2.min(t.elapsed().as_secs_f64());
        std::hint::black_box(x);
    }
    println!("basins {:.2} ms acc {:.2} ms", b1 * 1e3, b2 * 1e3);
}
