//! The bundled template: counts, welding, parts, rest skeleton and tips.

use phrit::Template;
use phrit::skeleton::{Finger, NUM_PARTS};

#[test]
fn bundled_template_views() {
    let t = Template::bundled().expect("bundled template loads");
    assert_eq!(t.render.positions.len(), 1360);
    assert_eq!(t.geometry.positions.len(), 1159);
    assert_eq!(t.render.triangles.len(), 2314);
    assert_eq!(t.render_to_geometry.len(), 1360);
    assert!(
        t.geometry.is_watertight(),
        "welded template must be watertight"
    );
    for (r, &g) in t.render_to_geometry.iter().enumerate() {
        assert_eq!(t.render.positions[r], t.geometry.positions[g as usize]);
    }
    for w in &t.weights {
        let s: f32 = w.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
    }
    let dominant = t.dominant_parts();
    for p in 0..NUM_PARTS {
        let n = dominant.iter().filter(|&&d| d == p).count();
        assert!(n > 5, "part {p} dominates only {n} vertices");
    }
}

#[test]
fn tips_lie_on_the_surface_at_real_lengths() {
    let t = Template::bundled().unwrap();
    let kp = t.rest.hand_points();
    for f in Finger::ALL {
        let tip = kp[f.keypoint(3)];
        let d = t.geometry.distance_to(tip);
        assert!(d < 1e-5, "{} tip is {d} m off the surface", f.name());
        let distal = tip.distance(kp[f.keypoint(2)]);
        println!("{} distal {:.1} mm", f.name(), distal * 1e3);
    }
    for f in [Finger::Index, Finger::Middle, Finger::Ring] {
        let distal = kp[f.keypoint(3)].distance(kp[f.keypoint(2)]);
        assert!(
            (0.018..0.027).contains(&distal),
            "{} DIP→tip {distal}",
            f.name()
        );
    }
}
