//! Which model a capture holds, from its data as well as its product-id byte.
//!
//! The byte is not always right: early VLP-16 firmware sends 0x21, the HDL-32E's id, and
//! an HDL-32E before 2016 may send nothing useful. The packets' own timing is: each model
//! sends a packet per 12 blocks (6 in dual-return mode) at its fixed block period, so the
//! median time between the packets' timestamps names the model (VLP-16 1,327.1 µs,
//! HDL-32E 553.0 µs, VLP-32C 663.6 µs; halved in dual mode). A model declared in the
//! recording file wins over either, but not over both: where the byte and the timing both
//! name another model the declaration is refused, with both pieces of evidence, unless it
//! is forced (then it is obeyed with a warning). Where the byte and the timing disagree,
//! the timing wins and the reason says so.

use super::model::Model;

/// Relative tolerance of a measured packet period against a model's.
pub const PERIOD_TOLERANCE: f64 = 0.02;

/// What a capture's packets say about its model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Evidence {
    /// The product-id byte most packets carry.
    pub product: Option<u8>,
    /// The median time between consecutive data packets' timestamps, µs.
    pub period_us: Option<f64>,
    /// Whether most packets are dual-return.
    pub dual: bool,
    /// The median of the capture time less the packet's own time over the timed packets,
    /// µs: how far the sensor's clock is from the capture's.
    pub clock_offset_us: Option<i64>,
}

/// The model a capture is read as, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The model.
    pub model: Model,
    /// Why, in a sentence.
    pub reason: String,
    /// Where a forced model is obeyed against the packets: what they say, for the user.
    pub warning: Option<String>,
}

/// The model whose packet period the measured one is, within [`PERIOD_TOLERANCE`].
pub fn by_timing(period_us: f64, dual: bool) -> Option<Model> {
    Model::ALL.into_iter().find(|m| {
        let p = m.packet_us(dual);
        (period_us - p).abs() <= PERIOD_TOLERANCE * p
    })
}

/// Decides the model of a capture from `declared` (the recording file's `model:`, obeyed
/// whatever the packets say where `forced`) and the packets' `evidence`; an error says
/// what was seen and how to say the model outright.
pub fn detect(
    declared: Option<Model>,
    forced: bool,
    evidence: &Evidence,
) -> Result<Detection, String> {
    let product = evidence.product.and_then(Model::from_product_id);
    let timing = evidence.period_us.and_then(|p| by_timing(p, evidence.dual));
    let period = |p: f64| format!("{p:.1} µs");
    if let Some(model) = declared {
        let dual = if evidence.dual { ", dual return" } else { "" };
        if let (Some(b), Some(m), Some(t), Some(p)) =
            (evidence.product, product, timing, evidence.period_us)
        {
            if m != model && t != model {
                let against = format!(
                    "product id 0x{b:02X} is the {m}'s, and the packets come every {}, the {t}'s period ({}{dual}; the {model}'s is {})",
                    period(p),
                    period(t.packet_us(evidence.dual)),
                    period(model.packet_us(evidence.dual)),
                );
                if !forced {
                    return Err(format!(
                        "model: declares {model}, but the packets say otherwise: {against}; remove model: to read the capture as detected, or write model: Force(\"{}\") to read it as {model} all the same",
                        model.name()
                    ));
                }
                return Ok(Detection {
                    model,
                    reason: format!("forced by model: Force(..) in the recording file, against the packets ({against})"),
                    warning: Some(format!("read as {model}, as model: Force(..) says, although {against}")),
                });
            }
        }
        let mut reason = if forced {
            "forced by model: Force(..) in the recording file".to_string()
        } else {
            "declared by model: in the recording file".to_string()
        };
        if let (Some(t), Some(p)) = (timing, evidence.period_us) {
            if t != model {
                reason += &format!(" (its packets come every {}, the {t}'s period)", period(p));
            }
        }
        return Ok(Detection {
            model,
            reason,
            warning: None,
        });
    }
    match (product, timing) {
        (Some(m), t) if t.is_none() || t == Some(m) => Ok(Detection {
            model: m,
            warning: None,
            reason: format!(
                "product id 0x{:02X}{}",
                m.product_id(),
                if t.is_some() {
                    ", and the packets' timing agrees"
                } else {
                    ""
                }
            ),
        }),
        (_, Some(t)) => {
            let p = evidence.period_us.unwrap_or_default();
            let byte = match (evidence.product, product) {
                (Some(b), Some(m)) => format!("product id 0x{b:02X} says {m}"),
                (Some(b), None) => format!("product id 0x{b:02X} is no known model's"),
                (None, _) => "no product id".to_string(),
            };
            Ok(Detection {
                model: t,
                warning: None,
                reason: format!(
                    "{byte}, but the packets come every {}, the {t}'s period ({}{}): read as {t}",
                    period(p),
                    period(t.packet_us(evidence.dual)),
                    if evidence.dual { ", dual return" } else { "" }
                ),
            })
        }
        _ => Err(format!(
            "cannot tell the Velodyne model: {}, {}; say it with model: (VLP-16, HDL-32E or VLP-32C) in the recording file",
            evidence.product.map_or("no product id".to_string(), |b| format!(
                "product id 0x{b:02X} is none of 0x22 (VLP-16), 0x21 (HDL-32E), 0x28 (VLP-32C)"
            )),
            evidence.period_us.map_or("too few packets to time".to_string(), |p| format!(
                "and packets every {} match no model's period",
                period(p)
            ))
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evidence(product: Option<u8>, period_us: Option<f64>, dual: bool) -> Evidence {
        Evidence {
            product,
            period_us,
            dual,
            clock_offset_us: None,
        }
    }

    #[test]
    fn the_timing_corrects_a_wrong_product_id() {
        // VeloView's 2014 capture: 0x21 (HDL-32E) on VLP-16 data, 754 packets/s.
        let d = detect(None, false, &evidence(Some(0x21), Some(1326.0), false)).unwrap();
        assert_eq!(d.model, Model::Vlp16);
        assert!(
            d.reason.contains("0x21 says HDL-32E") && d.reason.contains("1326.0 µs"),
            "{}",
            d.reason
        );
        // The byte and the timing agree.
        let d = detect(None, false, &evidence(Some(0x21), Some(553.0), false)).unwrap();
        assert_eq!(
            (d.model, d.reason.as_str()),
            (
                Model::Hdl32e,
                "product id 0x21, and the packets' timing agrees"
            )
        );
        // Dual return halves the period: a VLP-16 dual and a VLP-32C single share 663.6 µs.
        assert_eq!(by_timing(663.5, true), Some(Model::Vlp16));
        assert_eq!(by_timing(663.5, false), Some(Model::Vlp32c));
        assert_eq!(by_timing(331.8, true), Some(Model::Vlp32c));
        assert_eq!(by_timing(1000.0, false), None);
        // One packet: the byte alone.
        assert_eq!(
            detect(None, false, &evidence(Some(0x28), None, false))
                .unwrap()
                .model,
            Model::Vlp32c
        );
        // Declared wins over one of the two, and the reason notes the timing's disagreement.
        let d = detect(
            Some(Model::Vlp32c),
            false,
            &evidence(Some(0x28), Some(1327.0), false),
        )
        .unwrap();
        assert_eq!((d.model, d.warning), (Model::Vlp32c, None));
        assert!(d.reason.contains("VLP-16's period"), "{}", d.reason);
        // VeloView's VLP-16 capture declared a VLP-16: its 0x21 byte alone disagrees.
        let d = detect(
            Some(Model::Vlp16),
            false,
            &evidence(Some(0x21), Some(1326.0), false),
        )
        .unwrap();
        assert_eq!(d.reason, "declared by model: in the recording file");
        // Both against it: refused with both pieces of evidence and the way out.
        let e = detect(
            Some(Model::Hdl32e),
            false,
            &evidence(Some(0x22), Some(1327.0), false),
        )
        .unwrap_err();
        assert_eq!(
            e,
            "model: declares HDL-32E, but the packets say otherwise: product id 0x22 is the VLP-16's, and the packets come every 1327.0 µs, the VLP-16's period (1327.1 µs; the HDL-32E's is 553.0 µs); remove model: to read the capture as detected, or write model: Force(\"HDL-32E\") to read it as HDL-32E all the same"
        );
        // Forced: obeyed, with a warning.
        let d = detect(
            Some(Model::Hdl32e),
            true,
            &evidence(Some(0x22), Some(1327.0), false),
        )
        .unwrap();
        assert_eq!(d.model, Model::Hdl32e);
        assert!(
            d.reason.starts_with("forced by model: Force(..)"),
            "{}",
            d.reason
        );
        assert!(d
            .warning
            .unwrap()
            .contains("product id 0x22 is the VLP-16's"));
        // Neither: an error that says what to write.
        let e = detect(None, false, &evidence(Some(0x99), Some(1000.0), false)).unwrap_err();
        assert!(
            e.contains("0x99") && e.contains("1000.0 µs") && e.contains("model:"),
            "{e}"
        );
        let e = detect(None, false, &evidence(None, None, false)).unwrap_err();
        assert!(
            e.contains("no product id") && e.contains("too few packets"),
            "{e}"
        );
    }
}
