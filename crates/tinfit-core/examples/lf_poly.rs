use std::time::Instant;
use tinfit_core::landforms::*;
fn read_f64(p: &str) -> Vec<f64> {
    std::fs::read(p).unwrap().chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}
fn main() {
    let d = "/tmp/lf/data/fbm1025";
    let g = Grid::new(1025, 1025).unwrap();
    let (f, t) = (read_f64(&format!("{d}.f")), read_f64(&format!("{d}.t")));
    let valid: Vec<bool> = std::fs::read(format!("{d}.v")).unwrap().iter().map(|&b| b != 0).collect();
    let (up, _) = flow::trees(&f, &valid, g);
    let (peaks, basin) = flow::basins(&up, &valid).unwrap();
    let s = flow::summits(&f, 1.0, &valid, &peaks, &basin, g);
    let b = flow::breach(&up, &s, 10.0).unwrap();
    let acc = flow::accumulation(&b, &valid).unwrap();
    let child = lines::network(&b, &valid, &t, 1.0, &acc, 6.0, 20.0);
    let mut best = std::collections::BTreeMap::<&str, f64>::new();
    for _ in 0..20 {
        let mut t0 = Instant::now();
        let mut lap = |name: &'static str, best: &mut std::collections::BTreeMap<&str, f64>| {
            let e = t0.elapsed().as_secs_f64();
            t0 = Instant::now();
            let v = best.entry(name).or_insert(1e9);
            *v = v.min(e);
        };
        let mut set = skeleton::Canvas::new(g);
        lap("0 canvas", &mut best);
        for &c in &child {
            set.insert(c as usize);
            set.insert(b[c as usize] as usize);
        }
        lap("1 insert", &mut best);
        set.fill_holes(25.0, |i| valid[i]);
        lap("2 fill", &mut best);
        set.thin();
        lap("3 thin", &mut best);
        set.drop_small(8);
        lap("4 drop", &mut best);
        let ch = set.trace(&[], |i| f[i as usize]);
        lap("5 trace", &mut best);
        let pr = lines::prune(ch, g.w, 10.0, &[]);
        lap("6 prune", &mut best);
        std::hint::black_box(pr);
        let p = lines::polylines(&b, &child, &f, 1.0, &valid, g, lines::Shape { min_length: 10.0, segment_tol: 1.0 });
        lap("7 polylines", &mut best);
        std::hint::black_box(p);
    }
    for (k, v) in &best {
        println!("{k:12} {:.2} ms", v * 1e3);
    }
}
