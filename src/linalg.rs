//! Small dense linear algebra for the damped least-squares steps of the IK drag and of
//! fitting: one Gaussian-elimination solve, and the one Levenberg-Marquardt solver.

/// Solves `a x = b` by Gaussian elimination with partial pivoting (`None` if singular).
pub fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            if f != 0.0 {
                let (top, bottom) = a.split_at_mut(row);
                for (x, p) in bottom[0][col..n].iter_mut().zip(&top[col][col..n]) {
                    *x -= f * p;
                }
                b[row] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| a[i][k] * x[k]).sum();
        x[i] = (b[i] - s) / a[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// How [`levenberg_marquardt`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmSettings {
    /// Most iterations.
    pub iterations: usize,
    /// The forward-difference step of the Jacobian.
    pub step: f32,
    /// Damping increases tried per iteration before giving up.
    pub tries: usize,
    /// An iteration whose decrease is at most this fraction of the cost reached ends the
    /// solve (0: any decrease goes on).
    pub min_gain: f64,
    /// The solve ends once the cost is below this.
    pub done_below: f64,
}

/// ‖r‖², summed in f64.
fn cost(r: &[f32]) -> f64 {
    r.iter().map(|v| (*v as f64).powi(2)).sum()
}

/// Minimises ‖r(x)‖² by Levenberg-Marquardt over the coordinates `free` of `x` (the others
/// held), with a forward-difference Jacobian; parameters at which `r` is undefined are
/// rejected like uphill steps. Returns the cost reached (infinite, `x` unchanged, where `r`
/// is undefined at the start) and the iterations used.
pub fn levenberg_marquardt(
    r: &dyn Fn(&[f32]) -> Option<Vec<f32>>,
    x: &mut [f32],
    free: &[usize],
    settings: LmSettings,
) -> (f64, usize) {
    let Some(mut res) = r(x) else {
        return (f64::INFINITY, 0);
    };
    let n = free.len();
    let mut c = cost(&res);
    let mut lambda = 1e-3f64;
    let h = settings.step;
    let mut used = 0;
    for it in 0..settings.iterations {
        used = it + 1;
        let m = res.len();
        let mut jac = vec![0.0f64; n * m];
        for (j, &i) in free.iter().enumerate() {
            let mut xj = x.to_vec();
            xj[i] += h;
            if let Some(rj) = r(&xj) {
                for (k, (a, b)) in rj.iter().zip(&res).enumerate().take(m) {
                    jac[j * m + k] = ((a - b) / h) as f64;
                }
            }
        }
        let mut jtj = vec![vec![0.0f64; n]; n];
        let mut jtr = vec![0.0f64; n];
        for a in 0..n {
            let ja = &jac[a * m..(a + 1) * m];
            for b in a..n {
                let jb = &jac[b * m..(b + 1) * m];
                let v: f64 = ja.iter().zip(jb).map(|(p, q)| p * q).sum();
                jtj[a][b] = v;
                jtj[b][a] = v;
            }
            jtr[a] = ja.iter().zip(&res).map(|(p, q)| p * *q as f64).sum();
        }
        let mut improved = false;
        for _ in 0..settings.tries {
            let mut a = jtj.clone();
            for (i, row) in a.iter_mut().enumerate() {
                row[i] += lambda * (row[i] + 1e-9);
            }
            let Some(delta) = solve(a, jtr.iter().map(|v| -v).collect()) else {
                lambda *= 10.0;
                continue;
            };
            let mut xn = x.to_vec();
            for (&i, d) in free.iter().zip(&delta) {
                xn[i] += *d as f32;
            }
            if let Some(rn) = r(&xn) {
                let cn = cost(&rn);
                if cn < c {
                    let gain = c - cn;
                    x.copy_from_slice(&xn);
                    res = rn;
                    c = cn;
                    lambda = (lambda * 0.3).max(1e-9);
                    improved = gain > settings.min_gain * c.max(1e-12);
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || c < settings.done_below {
            break;
        }
    }
    (c, used)
}
