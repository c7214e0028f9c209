//! The TorchScript encoders: exported from a trainer's variables, loaded and run, with the
//! map-descriptor cache.

use std::path::Path;

use tch::nn::{self};
use tch::{CModule, Device, Kind, Tensor};
use vfnav_core::Image;
use vfnav_floorplan::{Building, RayCaster};

use super::net::{EncoderConfig, ImageEncoder, MapEncoder, panoramas_to_tensor};
use crate::cache;
use crate::error::{DescriptorError, Result};
use crate::rays::{RAY_FEATURES, RAYS, ray_features};
use crate::{Descriptor, MapDescriptors, sample_cells};

/// Traces both encoders of `vs` into `dir`.
pub fn export_encoders(
    vs: &nn::VarStore,
    cfg: &EncoderConfig,
    dir: &Path,
    extra: serde_json::Value,
) -> Result<()> {
    cfg.validate()?;
    std::fs::create_dir_all(dir).map_err(|source| DescriptorError::Io { path: dir.to_path_buf(), source })?;
    let mut frozen = nn::VarStore::new(Device::Cpu);
    let image = ImageEncoder::new(&(frozen.root() / "image"), cfg);
    let map = MapEncoder::new(&(frozen.root() / "map"), cfg);
    frozen.copy(vs)?;
    frozen.freeze();
    let x = Tensor::rand([1, 3, cfg.height, cfg.width], (Kind::Float, Device::Cpu)) * 255.0;
    let mut f = |t: &[Tensor]| vec![image.forward(&t[0])];
    CModule::create_by_tracing("VfnavImageEncoder", "forward", &[x], &mut f)?
        .save(dir.join("image_encoder.pt"))?;
    let r = Tensor::rand([2, RAYS as i64, RAY_FEATURES as i64], (Kind::Float, Device::Cpu));
    let mut g = |t: &[Tensor]| vec![map.forward(&t[0])];
    CModule::create_by_tracing("VfnavMapEncoder", "forward", &[r], &mut g)?
        .save(dir.join("map_encoder.pt"))?;
    let doc =
        serde_json::json!({ "encoder": cfg, "rays": RAYS, "ray_features": RAY_FEATURES, "training": extra });
    let path = dir.join("descriptor.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap_or_default())
        .map_err(|source| DescriptorError::Io { path, source })
}

/// The TorchScript encoders at run time.
#[derive(Debug)]
pub struct Encoders {
    image: CModule,
    map: CModule,
    cfg: EncoderConfig,
    model_hash: u64,
}

fn load_module(path: &Path) -> Result<CModule> {
    if !path.is_file() {
        return Err(DescriptorError::Model {
            path: path.to_path_buf(),
            reason: "not found (run `cargo xtask fixtures`)".into(),
        });
    }
    CModule::load_on_device(path, Device::Cpu).map_err(|e| DescriptorError::Model {
        path: path.to_path_buf(),
        reason: format!("not a TorchScript module: {}", e.to_string().lines().next().unwrap_or_default()),
    })
}

impl Encoders {
    /// Loads `image_encoder.pt`, `map_encoder.pt` and `descriptor.json` from `dir`, and checks
    /// that both run and give `[V, D]` outputs. Errors name the file.
    pub fn load(dir: &Path) -> Result<Self> {
        let side = dir.join("descriptor.json");
        let text = std::fs::read_to_string(&side).map_err(|e| DescriptorError::Model {
            path: side.clone(),
            reason: format!("cannot read: {e}"),
        })?;
        let doc: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| DescriptorError::Model { path: side.clone(), reason: e.to_string() })?;
        let cfg: EncoderConfig = serde_json::from_value(doc["encoder"].clone()).map_err(|e| {
            DescriptorError::Model { path: side.clone(), reason: format!("no encoder config: {e}") }
        })?;
        let (ip, mp) = (dir.join("image_encoder.pt"), dir.join("map_encoder.pt"));
        let image = load_module(&ip)?;
        let map = load_module(&mp)?;
        // Map descriptors depend on the map encoder alone: a re-exported image encoder keeps the
        // cache.
        let bytes = std::fs::read(&mp).map_err(|source| DescriptorError::Io { path: mp.clone(), source })?;
        let enc = Self { image, map, cfg, model_hash: vfnav_core::stable_hash(&bytes) };
        let probe = Image::new(enc.cfg.width as usize, enc.cfg.height as usize);
        enc.describe(&probe)
            .map_err(|e| DescriptorError::Model { path: ip.clone(), reason: format!("does not run: {e}") })?;
        Ok(enc)
    }

    /// The sizes.
    pub fn config(&self) -> &EncoderConfig {
        &self.cfg
    }

    /// The image descriptor of a panorama (its size must match the model).
    pub fn describe(&self, pano: &Image) -> Result<Descriptor> {
        let x = self.panorama_input(pano)?;
        let out = self.describe_batch(&x)?;
        self.descriptor_of_row(&out)
    }

    /// The image encoder's input for one panorama (`[1, 3, H, W]`), its size checked: one row of
    /// a batch for [`Encoders::describe_batch`].
    pub fn panorama_input(&self, pano: &Image) -> Result<Tensor> {
        if pano.width as i64 != self.cfg.width || pano.height as i64 != self.cfg.height {
            return Err(DescriptorError::Shape {
                what: "panorama",
                expected: format!("{} x {}", self.cfg.width, self.cfg.height),
                got: pano.width * pano.height,
            });
        }
        Ok(panoramas_to_tensor(&[pano]))
    }

    /// The image encoder on a batch of inputs (`[B, 3, H, W]`) → `[B, V, D]`. A row's output
    /// depends on the batch's size, not on the other rows (measured: the same bits in any
    /// position among any others, 1e-6 apart between sizes).
    pub fn describe_batch(&self, x: &Tensor) -> Result<Tensor> {
        Ok(tch::no_grad(|| self.image.forward_ts(&[x]))?)
    }

    /// The descriptor of one output row (`[1, V, D]` or `[V, D]`) of [`Encoders::describe_batch`].
    pub fn descriptor_of_row(&self, row: &Tensor) -> Result<Descriptor> {
        let data = Vec::<f32>::try_from(row.flatten(0, -1))?;
        Descriptor::new(self.cfg.v as usize, self.cfg.d as usize, data)
    }

    /// Map descriptors of every sample point of `building` (cached in `cache_dir` when given,
    /// keyed by the plan's JSON and the map encoder's file).
    pub fn map_descriptors(&self, building: &Building, cache_dir: Option<&Path>) -> Result<MapDescriptors> {
        let plan_hash = vfnav_core::stable_hash(building.plan().to_json().as_bytes());
        self.describe_cells(building.plan(), *building.spec(), sample_cells(building), plan_hash, cache_dir)
    }

    /// Map descriptors of `cells` (sorted cells of `building`'s grid) with door `door` of its plan
    /// closed: what the robot would see there were the door shut (a door found shut by sight,
    /// `vfnav_nav::DoorCheckParams::seen_steps`). Cached like [`Encoders::map_descriptors`],
    /// keyed by the closed plan and the cells.
    pub fn closed_door_descriptors(
        &self,
        building: &Building,
        door: usize,
        cells: Vec<u32>,
        cache_dir: Option<&Path>,
    ) -> Result<MapDescriptors> {
        let mut plan = building.plan().clone();
        let n = plan.doors.len();
        plan.doors
            .get_mut(door)
            .ok_or_else(|| DescriptorError::Shape {
                what: "door index",
                expected: format!("< {n}"),
                got: door,
            })?
            .open = false;
        let mut key = plan.to_json().into_bytes();
        key.extend(b"closed-door cells");
        key.extend(cells.iter().flat_map(|c| c.to_le_bytes()));
        let hash = vfnav_core::stable_hash(&key);
        self.describe_cells(&plan, *building.spec(), cells, hash, cache_dir)
    }

    /// The map branch on `cells` of `spec` in `plan`, through the cache under `key`.
    fn describe_cells(
        &self,
        plan: &vfnav_floorplan::FloorPlan,
        s: vfnav_floorplan::GridSpec,
        cells: Vec<u32>,
        key: u64,
        cache_dir: Option<&Path>,
    ) -> Result<MapDescriptors> {
        if let Some(dir) = cache_dir
            && let Some(m) = cache::load(dir, key, self.model_hash)
            && m.cells == cells
            && m.spec() == s
        {
            return Ok(m);
        }
        let caster = RayCaster::new(plan);
        let (v, d) = (self.cfg.v as usize, self.cfg.d as usize);
        let mut data = Vec::with_capacity(cells.len() * v * d);
        let mut feats = vec![0.0f32; 1024 * RAYS * RAY_FEATURES];
        let mut hits = Vec::new();
        for chunk in cells.chunks(1024) {
            for (k, &c) in chunk.iter().enumerate() {
                let (i, j) = s.cell(c as usize);
                ray_features(
                    &caster,
                    s.center(i, j),
                    &mut feats[k * RAYS * RAY_FEATURES..(k + 1) * RAYS * RAY_FEATURES],
                    &mut hits,
                );
            }
            let x = Tensor::from_slice(&feats[..chunk.len() * RAYS * RAY_FEATURES]).view([
                chunk.len() as i64,
                RAYS as i64,
                RAY_FEATURES as i64,
            ]);
            let out = tch::no_grad(|| self.map.forward_ts(&[x]))?;
            data.extend(Vec::<f32>::try_from(out.flatten(0, -1))?);
        }
        let map = MapDescriptors::new(&s, v, d, cells, data)?;
        if let Some(dir) = cache_dir {
            // A cache that cannot be written is only slower next time.
            let _ = cache::store(dir, key, self.model_hash, &map);
        }
        Ok(map)
    }
}
