use std::time::Instant;
use tinfit_core::landforms::*;
fn read_f64(p: &str) -> Vec<f64> {
    std::fs::read(p).unwrap().chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}
fn main() {
    let name = std::env::args().nth(1).unwrap_or("fbm1025".into());
    let d = format!("/tmp/lf/data/{name}");
    let sh: Vec<i64> = std::fs::read(format!("{d}.shape")).unwrap().chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
    let g = Grid::new(sh[0] as usize, sh[1] as usize).unwrap();
    let (f, z, t) = (read_f64(&format!("{d}.f")), read_f64(&format!("{d}.z")), read_f64(&format!("{d}.t")));
    let valid: Vec<bool> = std::fs::read(format!("{d}.v")).unwrap().iter().map(|&b| b != 0).collect();
    let mut best = std::collections::BTreeMap::<String, f64>::new();
    for _ in 0..25 {
        let mut lap = {
            let mut t0 = Instant::now();
            move |name: &str, best: &mut std::collections::BTreeMap<String, f64>| {
                let e = t0.elapsed().as_secs_f64();
                t0 = Instant::now();
                let b = best.entry(name.to_string()).or_insert(1e9);
                *b = b.min(e);
            }
        };
        let t0 = Instant::now();
        let (up, _down) = flow::trees(&f, &valid, g);
        if std::env::var_os("TINFIT_LAP").is_some() {
            eprintln!("start {:?} end {:?}", t0, Instant::now());
        }
        lap("a trees", &mut best);
        let inner = grid::interior(&valid, g);
        lap("b interior", &mut best);
        let (peaks, root) = flow::basins(&up, &valid).unwrap();
        lap("c roots", &mut best);
        let s = flow::summits(&f, 1.0, &valid, &peaks, &root, g);
        lap("d summits", &mut best);
        let _e = extrema::select(&z, 1.0, &inner, &root, &s, g, 10.0, 5.0, 2);
        lap("e select", &mut best);
        let b = flow::breach(&up, &s, 10.0).unwrap();
        lap("f breach", &mut best);
        let acc = flow::accumulation(&b, &valid).unwrap();
        lap("g acc", &mut best);
        let child = lines::network(&b, &valid, &t, 1.0, &acc, 6.0, 20.0);
        lap("h network", &mut best);
        let mut mask = vec![false; g.len()];
        for &c in &child {
            mask[c as usize] = true;
            mask[b[c as usize] as usize] = true;
        }
        lap("i mask", &mut best);
        let fl = skeleton::fill_holes(&mask, g, 25.0);
        lap("j fill", &mut best);
        let th = skeleton::thin(&fl, g);
        lap("k thin", &mut best);
        let sk = skeleton::drop_small(&th, g, 8);
        lap("l drop", &mut best);
        let ch = skeleton::trace(&sk, g, &[], |i| f[i as usize]);
        lap("m trace", &mut best);
        let n = ch.len();
        let pr = lines::prune(ch, g.w, 10.0, &[]);
        lap("n prune", &mut best);
        if best.len() < 20 {
            eprintln!("chains {n} pruned {} child {} mask {}", pr.len(), child.len(), mask.iter().filter(|&&v| v).count());
        }
        let _ = lines::polylines(&b, &child, &f, 1.0, &valid, g, lines::Shape { min_length: 10.0, segment_tol: 1.0 });
        lap("o polylines", &mut best);
    }
    for (k, v) in &best {
        println!("{k:14} {:7.2} ms", v * 1000.0);
    }
}
#[allow(dead_code)]
fn x() {}
