//! Widening the LSTM of a trained network without changing what it computes (Net2Net-style):
//! the old hidden units keep their weights, the new units get fresh incoming weights and zero
//! outgoing ones (into the old units' gates, the next layer and the heads). The widened network
//! acts exactly as the old one until training moves the zero weights, and every new unit gets a
//! gradient from the start (through its outgoing weights), so a long run can be continued with
//! more capacity instead of starting over.

use tch::{Kind, Tensor, nn};

use crate::error::{PolicyError, Result};

/// How an old index along one dimension lands in the widened one.
#[derive(Clone, Copy, Debug, PartialEq)]
enum DimMap {
    /// Same size: index i stays i.
    Same,
    /// The hidden size (`old` → `new`): index i stays i, the new indices are new units.
    Hidden { old: i64, new: i64 },
    /// Four gate blocks of the hidden size (torch's LSTM rows i, f, g, o): index `g·old + k`
    /// moves to `g·new + k`.
    Gates { old: i64, new: i64 },
}

impl DimMap {
    fn of(old_len: i64, new_len: i64, old_h: i64, new_h: i64) -> Option<Self> {
        if old_len == new_len {
            Some(Self::Same)
        } else if old_len == old_h && new_len == new_h {
            Some(Self::Hidden { old: old_h, new: new_h })
        } else if old_len == 4 * old_h && new_len == 4 * new_h {
            Some(Self::Gates { old: old_h, new: new_h })
        } else {
            None
        }
    }

    fn map(self, i: i64) -> i64 {
        match self {
            Self::Same | Self::Hidden { .. } => i,
            Self::Gates { old, new } => (i / old) * new + i % old,
        }
    }
}

/// The widened value of one variable: `fresh` (the new network's initial value) with the old
/// values put in place. Along dimension 0 (the rows: a layer's outputs) the new indices keep
/// their fresh values; along dimension 1 (the inputs) the new hidden units' columns are zeroed
/// in the old rows, so no old unit and no head listens to a new unit.
fn widen_tensor(name: &str, old: &Tensor, fresh: &Tensor, old_h: i64, new_h: i64) -> Result<Tensor> {
    let (os, ns) = (old.size(), fresh.size());
    let bad = || PolicyError::Input {
        what: "widening",
        reason: format!(
            "variable {name} has shape {os:?} in the old network and {ns:?} in the new one, which is \
             not a widening of the hidden size {old_h} to {new_h}"
        ),
    };
    if os.len() != ns.len() || os.is_empty() || os.len() > 2 {
        return if os == ns { Ok(old.shallow_clone()) } else { Err(bad()) };
    }
    let rows = DimMap::of(os[0], ns[0], old_h, new_h).ok_or_else(bad)?;
    let cols =
        if os.len() == 2 { DimMap::of(os[1], ns[1], old_h, new_h).ok_or_else(bad)? } else { DimMap::Same };
    if rows == DimMap::Same && cols == DimMap::Same {
        return Ok(old.shallow_clone());
    }
    let to_vec = |t: &Tensor| -> Result<Vec<f32>> {
        Vec::<f32>::try_from(t.to_device(tch::Device::Cpu).to_kind(Kind::Float).flatten(0, -1))
            .map_err(|e| PolicyError::Input { what: "widening", reason: format!("{name}: {e}") })
    };
    let (o, mut w) = (to_vec(old)?, to_vec(fresh)?);
    let (oc, nc) = if os.len() == 2 { (os[1], ns[1]) } else { (1, 1) };
    for r in 0..os[0] {
        let nr = rows.map(r);
        if os.len() == 2 {
            // An old row listens to the old inputs only.
            if cols != DimMap::Same {
                w[(nr * nc) as usize..((nr + 1) * nc) as usize].fill(0.0);
            }
            for c in 0..oc {
                w[(nr * nc + cols.map(c)) as usize] = o[(r * oc + c) as usize];
            }
        } else {
            w[nr as usize] = o[r as usize];
        }
    }
    Ok(Tensor::from_slice(&w).view(ns.as_slice()).to_kind(fresh.kind()).to_device(fresh.device()))
}

/// Copies the variables of `old` (a network of LSTM hidden size `old_hidden`) into `new` (the
/// same network with hidden size `new_hidden` ≥ `old_hidden`), widened so that the new network
/// computes the same actions, values and auxiliary predictions. Variables of `new` that `old`
/// lacks keep their fresh values and are returned by name.
pub fn widen_vars(
    old: &nn::VarStore,
    old_hidden: i64,
    new: &mut nn::VarStore,
    new_hidden: i64,
) -> Result<Vec<String>> {
    if old_hidden <= 0 || new_hidden < old_hidden {
        return Err(PolicyError::Input {
            what: "widening",
            reason: format!("the hidden size can only grow, not go from {old_hidden} to {new_hidden}"),
        });
    }
    let olds = old.variables();
    let mut missing = Vec::new();
    let mut names: Vec<(String, Tensor)> = new.variables().into_iter().collect();
    names.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, mut var) in names {
        let Some(o) = olds.get(&name) else {
            missing.push(name);
            continue;
        };
        let value = widen_tensor(&name, o, &var, old_hidden, new_hidden)?;
        tch::no_grad(|| var.copy_(&value));
    }
    Ok(missing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aux::{AUX_PATH, AuxHead};
    use crate::net::{PolicyConfig, PolicyNet};
    use tch::Device;

    fn small(hidden: i64) -> PolicyConfig {
        PolicyConfig {
            image_size: 16,
            channels: vec![4, 8],
            visual_dim: 8,
            goal_dim: 4,
            action_dim: 4,
            hidden,
            groups: 2,
            ..PolicyConfig::default()
        }
    }

    fn build(hidden: i64, seed: i64) -> (nn::VarStore, PolicyNet, AuxHead) {
        tch::manual_seed(seed);
        let vs = nn::VarStore::new(Device::Cpu);
        let net = PolicyNet::new(&vs.root(), &small(hidden));
        let aux = AuxHead::new(&(vs.root() / AUX_PATH), hidden, 16);
        (vs, net, aux)
    }

    /// Random inputs for `t` steps of a batch of 3, with an episode start at step 2 in slot 1.
    fn inputs(t: i64) -> (Tensor, Tensor, Tensor, Tensor) {
        tch::manual_seed(99);
        let images = Tensor::rand([t, 3, 3, 16, 16], (Kind::Float, Device::Cpu)) * 255.0;
        let goals = Tensor::randn([t, 3, 3], (Kind::Float, Device::Cpu));
        let prev = Tensor::randint(5, [t, 3], (Kind::Int64, Device::Cpu));
        let masks = Tensor::ones([t, 3], (Kind::Float, Device::Cpu));
        let _ = masks.get(2).get(1).fill_(0.0);
        (images, goals, prev, masks)
    }

    #[test]
    fn a_widened_network_acts_exactly_as_the_old_one_step_by_step_and_over_sequences() {
        let (old_vs, old, old_aux) = build(6, 1);
        let (mut new_vs, new, new_aux) = build(10, 2);
        let missing = widen_vars(&old_vs, 6, &mut new_vs, 10).unwrap();
        assert!(missing.is_empty(), "{missing:?}");
        let (images, goals, prev, masks) = inputs(5);
        let (mut so, mut sn) = (old.zero_state(3), new.zero_state(3));
        for k in 0..5 {
            let (lo, vo, s1) = old.step(&images.get(k), &goals.get(k), &prev.get(k), &masks.get(k), &so);
            let (ln, vn, s2) = new.step(&images.get(k), &goals.get(k), &prev.get(k), &masks.get(k), &sn);
            assert!((&lo - &ln).abs().max().double_value(&[]) < 1e-6, "logits differ at step {k}");
            assert!((&vo - &vn).abs().max().double_value(&[]) < 1e-6, "values differ at step {k}");
            // The old units' state is the same; the new units are not idle.
            let (ho, hn) = (&s1.0, &s2.0);
            assert!((ho - hn.narrow(2, 0, 6)).abs().max().double_value(&[]) < 1e-6);
            assert!(hn.narrow(2, 6, 4).abs().max().double_value(&[]) > 1e-4);
            (so, sn) = (s1, s2);
        }
        let (lo, vo, co) = old.sequence_with_core(&images, &goals, &prev, &masks, &old.zero_state(3));
        let (ln, vn, cn) = new.sequence_with_core(&images, &goals, &prev, &masks, &new.zero_state(3));
        assert!((&lo - &ln).abs().max().double_value(&[]) < 1e-5);
        assert!((&vo - &vn).abs().max().double_value(&[]) < 1e-5);
        let (ao, an) = (co.apply(&old_aux.linear), cn.apply(&new_aux.linear));
        assert!((&ao - &an).abs().max().double_value(&[]) < 1e-5, "auxiliary predictions differ");
    }

    #[test]
    fn the_new_units_get_a_gradient_and_shrinking_or_foreign_shapes_are_refused() {
        let (old_vs, _, _) = build(6, 1);
        let (mut new_vs, new, _) = build(10, 2);
        widen_vars(&old_vs, 6, &mut new_vs, 10).unwrap();
        let (images, goals, prev, masks) = inputs(3);
        let (logits, values) = new.sequence(&images, &goals, &prev, &masks, &new.zero_state(3));
        (logits.pow_tensor_scalar(2).sum(Kind::Float) + values.sum(Kind::Float)).backward();
        let actor = new_vs.variables().remove("actor.weight").unwrap();
        let g = actor.grad();
        assert!(g.narrow(1, 6, 4).abs().max().double_value(&[]) > 1e-6, "no gradient reaches the new units");
        assert!(actor.narrow(1, 6, 4).abs().max().double_value(&[]) == 0.0);
        // Narrowing, and a network that differs elsewhere, are errors, not silent copies.
        let (mut narrow_vs, _, _) = build(4, 3);
        assert!(widen_vars(&old_vs, 6, &mut narrow_vs, 4).is_err());
        tch::manual_seed(4);
        let other_vs = nn::VarStore::new(Device::Cpu);
        let _ = PolicyNet::new(&other_vs.root(), &PolicyConfig { visual_dim: 12, ..small(10) });
        let (mut again, _, _) = build(10, 2);
        let e = widen_vars(&other_vs, 10, &mut again, 10).unwrap_err().to_string();
        assert!(e.contains("is not a widening"), "{e}");
    }
}
