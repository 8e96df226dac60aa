//! The controllers of a comparison, built from the experiment.

use lbmpc_baselines::{BlockController, CeLqr, Exploration, Gpc, LqrSettings, OracleLqr, TsLqr};
use lbmpc_plant::Policy;
use lbmpc_switch::Controller;

use lbmpc_sim::Experiment;
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
use lbmpc_sim::{Result, SimError};

/// A fresh controller of kind `kind` for `exp` (Algorithm 1 exactly as
/// `lbmpc run` builds it; the baselines with the same constants).
pub fn build_policy(exp: &Experiment, settings: &CompareSettings, kind: ControllerKind) -> Result<Box<dyn Policy>> {
    let fail = |message: String| SimError::Config {
        file: exp.file.clone(),
        key: "compare.controllers".into(),
        value: Some(kind.name().into()),
        reason: message,
    };
    let s = &settings.baseline;
    let (a, b) = (exp.plant.a(), exp.plant.b());
    let lqr = |exploration| LqrSettings { exploration, ..settings.lqr.clone() };
    let policy: Box<dyn Policy> = match kind {
        ControllerKind::Algorithm1 => {
            Box::new(Controller::new(exp.controller.clone()).map_err(|e| fail(e.to_string()))?)
        }
        ControllerKind::Oracle => Box::new(BlockController::oracle(s, a, b).map_err(|e| fail(e.to_string()))?),
        ControllerKind::OracleMpc => Box::new(BlockController::oracle_mpc(s, a, b).map_err(|e| fail(e.to_string()))?),
        ControllerKind::CeMpc => Box::new(BlockController::ce_mpc(s).map_err(|e| fail(e.to_string()))?),
        ControllerKind::DeadbeatOnly => Box::new(BlockController::deadbeat_only(s).map_err(|e| fail(e.to_string()))?),
        ControllerKind::CeLqr => Box::new(CeLqr::new(s, lqr(Exploration::Constant)).map_err(|e| fail(e.to_string()))?),
        ControllerKind::CeLqrDecaying => Box::new(
            CeLqr::new(s, lqr(Exploration::Decaying { t0: settings.decay_t0 })).map_err(|e| fail(e.to_string()))?,
        ),
        ControllerKind::OracleLqr => Box::new(OracleLqr::new(s, &settings.lqr, a, b).map_err(|e| fail(e.to_string()))?),
        ControllerKind::CeMpcDecaying => Box::new(
            BlockController::ce_mpc_decaying(s, settings.decay_t0, settings.decay_alpha)
                .map_err(|e| fail(e.to_string()))?,
        ),
        ControllerKind::TsLqr => Box::new(TsLqr::new(s, &settings.lqr, settings.ts).map_err(|e| fail(e.to_string()))?),
        ControllerKind::Gpc => Box::new(Gpc::new(s, &settings.lqr, settings.gpc).map_err(|e| fail(e.to_string()))?),
    };
    Ok(policy)
}
