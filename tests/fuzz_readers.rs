//! Property tests: valid PNG, PLY and JSON inputs mutated at random (bytes flipped, inserted,
//! removed, the file cut short) never make a reader panic; they decode or return an error.

use drape::io::depth::DepthImage;
use drape::io::intrinsics::Intrinsics;
use drape::io::mask::decode_mask_png;
use drape::io::ply::parse_cloud;
use proptest::prelude::*;

fn depth_png() -> Vec<u8> {
    let mut img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(24, 16);
    for (x, y, p) in img.enumerate_pixels_mut() {
        p.0[0] = (900 + 7 * x + 3 * y) as u16;
    }
    let mut bytes = Vec::new();
    image::DynamicImage::ImageLuma16(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    bytes
}

fn mask_png() -> Vec<u8> {
    let img = image::ImageBuffer::<image::Luma<u8>, Vec<u8>>::from_fn(24, 16, |x, _| {
        image::Luma([if x > 5 { 255 } else { 0 }])
    });
    let mut bytes = Vec::new();
    image::DynamicImage::ImageLuma8(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .unwrap();
    bytes
}

fn ply_ascii() -> Vec<u8> {
    let mut s = String::from("ply\nformat ascii 1.0\nelement vertex 6\nproperty double x\nproperty double y\nproperty double z\nproperty uchar boundary\nend_header\n");
    for i in 0..6 {
        s.push_str(&format!(
            "{} {} 1.0 {}\n",
            i as f64 * 0.1,
            i as f64 * 0.2,
            i % 2
        ));
    }
    s.into_bytes()
}

fn ply_binary() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
    for i in 0..5 {
        for v in [i as f32 * 0.1, 0.5, 1.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

fn intrinsics_json() -> Vec<u8> {
    br#"{"width":640,"height":480,"intrinsic_matrix":[525.0,0,0,0,525.0,0,319.5,239.5,1]}"#.to_vec()
}

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, u8),
    Remove(usize),
    Truncate(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Remove),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    prop::collection::vec(edit, 1..6)
}

fn mutate(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            Edit::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b.max(1),
            Edit::Insert(i, b) => bytes.insert(i % (bytes.len() + 1), b),
            Edit::Remove(i) if !bytes.is_empty() => {
                bytes.remove(i % n);
            }
            Edit::Truncate(i) => bytes.truncate(i % n),
            _ => {}
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn depth_png_reader_never_panics(e in edits()) {
        let _ = DepthImage::decode_png(&mutate(depth_png(), &e));
    }

    #[test]
    fn mask_png_reader_never_panics(e in edits()) {
        let _ = decode_mask_png(&mutate(mask_png(), &e));
    }

    #[test]
    fn ply_reader_never_panics(e in edits(), binary in any::<bool>()) {
        let base = if binary { ply_binary() } else { ply_ascii() };
        if let Ok(cloud) = parse_cloud(&mutate(base, &e)) {
            prop_assert!(cloud.points.iter().all(|p| p.iter().all(|v| v.is_finite())));
        }
    }

    #[test]
    fn intrinsics_reader_never_panics(e in edits()) {
        let bytes = mutate(intrinsics_json(), &e);
        if let Ok(k) = Intrinsics::parse(&String::from_utf8_lossy(&bytes)) {
            prop_assert!(k.fx > 0.0 && k.fy > 0.0 && k.width > 0 && k.height > 0);
        }
    }
}

#[test]
fn unmutated_inputs_decode() {
    assert!(DepthImage::decode_png(&depth_png()).is_ok());
    assert!(decode_mask_png(&mask_png()).is_ok());
    assert_eq!(parse_cloud(&ply_ascii()).unwrap().points.len(), 6);
    assert_eq!(parse_cloud(&ply_binary()).unwrap().points.len(), 5);
    assert!(Intrinsics::parse(&String::from_utf8_lossy(&intrinsics_json())).is_ok());
}
