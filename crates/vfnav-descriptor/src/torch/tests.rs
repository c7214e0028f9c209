//! The encoders' and the trainer's tests.

use tch::nn::{self, OptimizerConfig};
use tch::{Device, Kind, Tensor};

use super::*;
use crate::Descriptor;
use crate::rays::{RAY_FEATURES, RAYS};
use vfnav_sim::Image;

#[test]
fn encoders_are_rotation_equivariant() {
    tch::manual_seed(0);
    let cfg = EncoderConfig::tiny();
    let vs = nn::VarStore::new(Device::Cpu);
    let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
    let map = MapEncoder::new(&(vs.root() / "map"), &cfg);
    let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
    let cols = cfg.width / cfg.v;
    // Rolling the panorama left by W/V columns (looking one segment further
    // counter-clockwise) shifts the descriptor by one segment.
    let a = image.forward(&x);
    let b = image.forward(&x.roll([-cols], [3]));
    let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
    assert!(d < 1e-4, "image branch: {d}");
    let r = Tensor::rand([2, RAYS as i64, RAY_FEATURES as i64], (Kind::Float, Device::Cpu));
    let per = RAYS as i64 / cfg.v;
    let a = map.forward(&r);
    let b = map.forward(&r.roll([-per], [1]));
    let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
    assert!(d < 1e-4, "map branch: {d}");
}

#[test]
fn the_resnet_image_branch_is_rotation_equivariant() {
    tch::manual_seed(1);
    for bottleneck in [true, false] {
        let cfg = EncoderConfig {
            width: 16 * 8,
            image_resnet: Some(ResNetConfig { stem: 8, blocks: vec![1, 2], widths: vec![4, 8], bottleneck }),
            ..EncoderConfig::tiny()
        };
        cfg.validate().unwrap();
        let vs = nn::VarStore::new(Device::Cpu);
        let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
        let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
        let a = image.forward(&x);
        assert_eq!(a.size(), [2, cfg.v, cfg.d]);
        let b = image.forward(&x.roll([-(cfg.width / cfg.v)], [3]));
        let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
        assert!(d < 1e-4, "ResNet image branch (bottleneck {bottleneck}): {d}");
    }
}

#[test]
fn the_compact_preset_gives_one_column_per_segment_of_its_small_panoramas() {
    tch::manual_seed(2);
    let cfg = EncoderConfig::compact();
    cfg.validate().unwrap();
    assert_eq!((cfg.width, cfg.height, cfg.image_stride()), (128, 32, 8));
    let vs = nn::VarStore::new(Device::Cpu);
    let image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
    let x = Tensor::rand([2, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
    let a = image.forward(&x);
    assert_eq!(a.size(), [2, 16, 128]);
    // A turn of one segment (8 columns) rolls the descriptor by one segment, with no
    // pooling in between: the last convolution's columns are the segments.
    let b = image.forward(&x.roll([-8], [3]));
    let d = (rotate_t(&a, 1) - b).abs().max().double_value(&[]);
    assert!(d < 1e-4, "compact image branch: {d}");
    assert!(EncoderConfig { width: 256, ..EncoderConfig::compact() }.validate().is_err());
}

#[test]
fn the_default_is_the_small_resnet_at_half_its_widths() {
    let (slim, small) = (EncoderConfig::default(), EncoderConfig::small());
    slim.validate().unwrap();
    assert_eq!((slim.width, slim.height, slim.d, slim.image_stride()), (256, 64, 128, 16));
    let (r, s) = (slim.image_resnet.clone().unwrap(), small.image_resnet.clone().unwrap());
    assert_eq!(r.widths.iter().map(|w| w * 2).collect::<Vec<_>>(), s.widths);
    assert_eq!((r.stem, &r.blocks), (s.stem, &s.blocks));
    let vs = nn::VarStore::new(Device::Cpu);
    let image = ImageEncoder::new(&(vs.root() / "image"), &slim);
    let x = Tensor::rand([1, 3, slim.height, slim.width], (Kind::Float, Device::Cpu)) * 255.0;
    assert_eq!(image.forward(&x).size(), [1, slim.v, slim.d]);
    // The committed encoders are the default's sizes (so `cargo xtask fixtures` remakes them).
    let committed =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/models/descriptor.json");
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(committed).unwrap()).unwrap();
    let cfg: EncoderConfig = serde_json::from_value(doc["encoder"].clone()).unwrap();
    assert_eq!(cfg, slim);
}

#[test]
fn the_resnet50_preset_is_resnet50() {
    let cfg = EncoderConfig::resnet50();
    cfg.validate().unwrap();
    let vs = nn::VarStore::new(Device::Cpu);
    let _image = ImageEncoder::new(&(vs.root() / "image"), &cfg);
    let count = |prefix: &str| -> i64 {
        vs.variables().iter().filter(|(k, _)| k.starts_with(prefix)).map(|(_, t)| t.numel() as i64).sum()
    };
    // torchvision's resnet50 without its classifier has 23,508,032 parameters (convolutions
    // without bias; a norm layer's weight and bias per channel, here GroupNorm's), then the
    // 1×1 projection 2048 → D with bias.
    assert_eq!(count("image.proj"), 2048 * 128 + 128);
    assert_eq!(count("image") - count("image.proj"), 23_508_032);
    // Sizes that do not fit are refused.
    assert!(EncoderConfig { width: 256, ..EncoderConfig::resnet50() }.validate().is_err());
    assert!(EncoderConfig { width: 255, ..EncoderConfig::default() }.validate().is_err());
    EncoderConfig::default().validate().unwrap();
    EncoderConfig::tiny().validate().unwrap();
    // The small ResNet: stem 3·16·49, blocks 16→32, 32→64, 64→128 (two 3×3 and a 1×1 skip
    // each), GroupNorm's two parameters per channel after every convolution; the default
    // at half those widths: blocks 16→16 (no skip projection), 16→32, 32→64.
    let trunk = |cfg: &EncoderConfig| -> i64 {
        let vs = nn::VarStore::new(Device::Cpu);
        let _image = ImageEncoder::new(&(vs.root() / "image"), cfg);
        vs.variables()
            .iter()
            .filter(|(k, _)| !k.starts_with("image.proj"))
            .map(|(_, t)| t.numel() as i64)
            .sum()
    };
    assert_eq!(trunk(&EncoderConfig::small()), 304_784);
    assert_eq!(trunk(&EncoderConfig::default()), 79_312);
}

#[test]
fn a_few_training_steps_lower_the_loss_on_a_fixed_batch() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = TrainConfig {
        encoder: EncoderConfig::tiny(),
        batch: 4,
        houses: 2,
        steps: 0,
        ..TrainConfig::default()
    };
    let mut t = Trainer::resume_or_new(cfg, dir.path()).unwrap();
    let (images, rot, rays, rand_rot) = t.batch();
    let mut opt = nn::Adam::default().build(&t.vs, 3e-3).unwrap();
    let before = t.loss_of_batch(&images, &rot, &rays, &rand_rot).double_value(&[]);
    for _ in 0..30 {
        let loss = t.loss_of_batch(&images, &rot, &rays, &rand_rot);
        opt.zero_grad();
        loss.backward();
        opt.step();
    }
    let after = t.loss_of_batch(&images, &rot, &rays, &rand_rot).double_value(&[]);
    assert!(after < before * 0.7, "loss {before} -> {after}");
    // Export and load back; a missing file is named.
    t.export(dir.path(), serde_json::json!({})).unwrap();
    let enc = Encoders::load(dir.path()).unwrap();
    let d = enc.describe(&Image::new(64, 16)).unwrap();
    assert_eq!((d.v, d.d), (16, 8));
    std::fs::remove_file(dir.path().join("map_encoder.pt")).unwrap();
    let e = Encoders::load(dir.path()).unwrap_err().to_string();
    assert!(e.contains("map_encoder.pt"), "{e}");
}

#[test]
fn a_run_resumes_from_its_checkpoint_and_refuses_another_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = cfg_tiny_steps(2);
    let mut t = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    t.run(dir.path(), &mut |_, _| {}).unwrap();
    let resumed = Trainer::resume_or_new(cfg.clone(), dir.path()).unwrap();
    assert_eq!(resumed.progress.steps, 2);
    assert_eq!(resumed.progress.loss, t.progress.loss);
    let other = TrainConfig { encoder: EncoderConfig { d: 4, ..EncoderConfig::tiny() }, ..cfg };
    let e = Trainer::resume_or_new(other, dir.path()).unwrap_err().to_string();
    assert!(e.contains("another configuration") && e.contains("progress.json"), "{e}");
    // The checkpoint is untouched.
    assert_eq!(Trainer::resume_or_new(cfg_tiny_steps(2), dir.path()).unwrap().progress.steps, 2);
}

fn cfg_tiny_steps(steps: usize) -> TrainConfig {
    TrainConfig { encoder: EncoderConfig::tiny(), batch: 2, houses: 1, steps, ..TrainConfig::default() }
}

#[test]
fn similarity_and_rotation_match_the_rust_math() {
    let a = Tensor::randn([1, 16, 8], (Kind::Float, Device::Cpu));
    let b = Tensor::randn([1, 16, 8], (Kind::Float, Device::Cpu));
    let to_desc =
        |t: &Tensor| Descriptor::new(16, 8, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()).unwrap();
    let want = crate::similarity(&to_desc(&a), &to_desc(&b)).unwrap();
    let got = similarity_t(&a, &b).double_value(&[0]) as f32;
    assert!((want - got).abs() < 1e-5);
    assert_eq!(to_desc(&rotate_t(&a, 3)), to_desc(&a).rotate(3));
}
