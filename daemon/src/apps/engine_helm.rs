//! The helm engine ([`backseat_helm::engine::Helm`], spec §4) as the sim's [`HelmCore`]:
//! bus mail in as engine [`Mail`], the engine's posts out in order with their `src_aux`.

use std::collections::BTreeSet;
use std::sync::Arc;

use backseat_helm::engine::{Helm, HelmConfig, Mail};

use crate::bus::Var;

use super::{helm_value, HelmCore, HelmFactory, HelmPost, HelmSetup};

/// pHelmIvP's engine behind the [`HelmCore`] interface.
pub struct EngineHelm {
    helm: Helm,
    mail: Vec<Mail>,
}

impl EngineHelm {
    /// Build from a vehicle's pHelmIvP block and behaviours. A configuration the
    /// reference would run as MALCONFIG is an error here, naming the reasons.
    pub fn new(setup: HelmSetup<'_>) -> Result<Self, String> {
        let cfg = HelmConfig::from_process_config(setup.community, setup.block);
        let helm = Helm::new(cfg, setup.mission).map_err(|e| e.to_string())?;
        if !helm.malconfig_reasons().is_empty() {
            return Err(format!(
                "helm configuration: {}",
                helm.malconfig_reasons().join("; ")
            ));
        }
        Ok(EngineHelm {
            helm,
            mail: Vec::new(),
        })
    }

    /// The engine.
    pub fn helm(&self) -> &Helm {
        &self.helm
    }
}

impl HelmCore for EngineHelm {
    fn subscriptions(&self) -> BTreeSet<String> {
        self.helm.subscriptions()
    }

    fn tick(&mut self, now: f64, mail: &[Arc<Var>]) -> Vec<HelmPost> {
        self.mail.clear();
        self.mail.extend(mail.iter().filter_map(|m| {
            Some(Mail {
                var: m.name.clone(),
                value: helm_value(&m.value)?,
                src: m.source.clone(),
                src_aux: m.source_aux.clone(),
                time: m.time.as_secs_f64(),
            })
        }));
        let out = self.helm.tick(now, &self.mail);
        out.posts
            .into_iter()
            .map(|p| HelmPost {
                var: p.var,
                value: p.value,
                src_aux: p.src_aux,
            })
            .collect()
    }
}

/// A [`HelmFactory`] of [`EngineHelm`]s: what `backseat sim` uses.
pub fn engine_helm() -> HelmFactory {
    Arc::new(|setup| Ok(Box::new(EngineHelm::new(setup)?) as Box<dyn HelmCore>))
}
