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
    for _ in 0..10 {
        let t = Instant::now();
        let (up, down) = flow::trees(&f, &valid, g);
        println!("{:?} {}", t.elapsed(), up[5] + down[7]);
    }
}
