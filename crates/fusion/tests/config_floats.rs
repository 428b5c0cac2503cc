//! Every float field of a pipeline config refuses NaN and ±∞ with an error naming it: the
//! config is written out as RON, each float value replaced in turn, and read back through
//! the one parse-and-validate path users' files take.

use dsgrid_fusion::baseline::Misses;
use dsgrid_fusion::sensor_model::{AlphaMdMode, FreeSpaceParams};
use dsgrid_fusion::PipelineConfig;
use dsgrid_io::syntax::{float_fields, with_float};

/// Configs that between them write every float field: the defaults, the recording
/// defaults (swept free space), α_MD as a mean, Swept misses for the Bayes grid.
fn variants() -> Vec<PipelineConfig> {
    let mut all = PipelineConfig::recording();
    all.sensor_model.alpha_md = AlphaMdMode::Mean {
        from: 2.0,
        to: 30.0,
    };
    all.log_odds.misses = Misses::Swept(FreeSpaceParams::default());
    all.use_fault_tolerant = true;
    vec![PipelineConfig::default(), all]
}

#[test]
fn every_float_field_refuses_nan_and_infinities() {
    let mut fields = std::collections::BTreeSet::new();
    let mut wrong = Vec::new();
    for config in variants() {
        let text = config.to_ron();
        assert!(PipelineConfig::from_str(&text, "c.ron").is_ok());
        let floats = float_fields(&text);
        assert!(floats.len() >= 25, "{} floats in\n{text}", floats.len());
        for f in &floats {
            fields.insert(f.field.clone());
            for bad in ["NaN", "inf", "-inf"] {
                let changed = with_float(&text, f, bad);
                match PipelineConfig::from_str(&changed, "c.ron") {
                    Ok(_) => wrong.push(format!("{}: {bad} accepted", f.field)),
                    Err(e)
                        if !(e.to_string().contains("c.ron")
                            && e.to_string().contains(&f.field)) =>
                    {
                        wrong.push(format!("{}: {bad} refused by {e}", f.field))
                    }
                    Err(_) => {}
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{wrong:#?}");
    // The fields the issue found accepting NaN are among those walked.
    assert!(fields.contains("fit_max_height"), "{fields:?}");
}

/// The RANSAC rules' edges: a tilt of 0° or 90° and a fit height of 0 are refused; the
/// largest fit height, 10 m, is accepted and anything above it refused.
#[test]
fn ransac_rules_refuse_their_edges() {
    let with = |edit: &dyn Fn(&mut PipelineConfig)| {
        let mut c = PipelineConfig::default();
        edit(&mut c);
        c.validate("c.ron").map_err(|e| e.to_string())
    };
    for tilt in [0.0, 90.0] {
        let e = with(&|c| c.ground.ransac.max_tilt_deg = tilt).unwrap_err();
        assert!(e.contains("ground.ransac.max_tilt_deg"), "{e}");
    }
    assert!(with(&|c| c.ground.ransac.max_tilt_deg = 89.9).is_ok());
    for h in [0.0, 10.01, -1.0] {
        let e = with(&|c| c.ground.ransac.fit_max_height = h).unwrap_err();
        assert!(
            e.contains("ground.ransac.fit_max_height") && e.contains("(0, 10] m"),
            "{e}"
        );
    }
    assert!(with(&|c| c.ground.ransac.fit_max_height = 10.0).is_ok());
    assert!(with(&|c| c.ground.ransac.fit_max_height = 0.01).is_ok());
}
