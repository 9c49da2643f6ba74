//! Benchmark v1's parameter set: the JSON of the parameters as v1 was published with, so that
//! v1's name stays its name as the model gains parameters. A parameter added after v1 is left
//! out of what v1 hashes and writes while it has the value that leaves every v1 run as it was
//! (the slack chain and the polygon effect off; the gear mesh's teeth, which only the gear-wear
//! fault reads and v1 never injects). Set otherwise (`--set chain.slack=true`), it is kept, and
//! the variant gets a name of its own.

use crate::dataset::manifest::hex;
use anyhow::{Result, ensure};
use sha2::{Digest, Sha256};
use sim_core::Params;

/// The parameters' compact JSON in v1's form.
pub fn json(p: &Params) -> Result<String> {
    let mut s = serde_json::to_string(p)?;
    // Compact JSON of a struct: each later field is `,"name":value` after the one before it,
    // and a key's quoted name cannot occur inside a string value (its quotes would be escaped).
    let mut drop = |field: String| -> Result<()> {
        ensure!(s.matches(&field).count() == 1, "the parameters' JSON holds {field} not exactly once");
        s = s.replacen(&field, "", 1);
        Ok(())
    };
    if !p.chain.slack {
        drop(",\"slack\":false".into())?;
    }
    drop(format!(",\"mesh_teeth\":{}", p.gearbox.mesh_teeth))?;
    if !p.sprocket.polygon {
        drop(format!(",\"sprocket\":{{\"teeth\":{},\"polygon\":false}}", p.sprocket.teeth))?;
    }
    Ok(s)
}

/// The same as [`json`], as a value for the written manifest.
pub fn value(p: &Params) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(p)?;
    let section =
        |v: &mut serde_json::Value, name: &str| v.get_mut(name).and_then(|s| s.as_object_mut()).cloned();
    let (Some(mut chain), Some(mut gearbox)) = (section(&mut v, "chain"), section(&mut v, "gearbox")) else {
        anyhow::bail!("the parameters' JSON has no chain or gearbox section");
    };
    if !p.chain.slack {
        chain.remove("slack");
    }
    gearbox.remove("mesh_teeth");
    let top = v.as_object_mut().expect("the parameters serialise to an object");
    top.insert("chain".into(), chain.into());
    top.insert("gearbox".into(), gearbox.into());
    if !p.sprocket.polygon {
        top.remove("sprocket");
    }
    Ok(v)
}

/// sha256 of [`json`], the manifest's `params_sha256` for a benchmark.
pub fn sha256(p: &Params) -> Result<String> {
    Ok(hex(&Sha256::digest(json(p)?.as_bytes())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_later_parameters_are_left_out_only_at_their_neutral_values() {
        let p = Params::joy_bls();
        let v1: serde_json::Value = serde_json::from_str(&json(&p).unwrap()).unwrap();
        assert!(v1.get("sprocket").is_none(), "{v1}");
        assert!(v1["chain"].get("slack").is_none() && v1["gearbox"].get("mesh_teeth").is_none());
        assert_eq!(v1["chain"]["pretension_n"], serde_json::json!(p.chain.pretension_n));
        let keys = |v: &serde_json::Value| {
            let o = v.as_object().unwrap();
            o.iter()
                .flat_map(|(k, s)| s.as_object().unwrap().keys().map(move |f| format!("{k}.{f}")))
                .collect::<Vec<_>>()
        };
        assert_eq!(keys(&v1), keys(&value(&p).unwrap()));
        let mut slack = p.clone();
        slack.chain.slack = true;
        slack.sprocket.polygon = true;
        let variant: serde_json::Value = serde_json::from_str(&json(&slack).unwrap()).unwrap();
        assert_eq!(variant["chain"]["slack"], true);
        assert_eq!(variant["sprocket"]["polygon"], true);
        assert_ne!(sha256(&p).unwrap(), sha256(&slack).unwrap());
        // The gear mesh's teeth never reach a v1 run, so they never reach its name.
        let mut teeth = p.clone();
        teeth.gearbox.mesh_teeth += 1;
        assert_eq!(sha256(&p).unwrap(), sha256(&teeth).unwrap());
    }
}
