//! Message shapes (JSON via serde) and their validating parsers.
//!
//! Two messages enter the perception pipeline:
//!
//! * [`MaskFrame`]: the output of the instance-segmentation network on one lidar
//!   image (the ROS node converts its message to this shape):
//!   ```json
//!   {"stamp": 12.30, "width": 1024, "height": 128,
//!    "detections": [{"mask": {"polygon": [[510.0, 40.0], [530.0, 40.0], [530.0, 90.0]]},
//!                    "confidence": 0.91, "class_id": 0},
//!                   {"mask": {"pixels": [[10, 3], [11, 3], [10, 4]]}, "confidence": 0.55}]}
//!   ```
//!   `stamp` is the measurement time of the lidar scan (s), `u` the column and
//!   `v` the row ([`crate::detection::Mask`]); `class_id` is optional.
//! * [`DetectionFrame`]: 2-D human positions in the world frame, the tracker's
//!   input:
//!   ```json
//!   {"stamp": 12.30, "detections": [{"position": [3.2, -1.0], "confidence": 0.9}]}
//!   ```
//!   Optionally a detection carries `"sigma": 0.08` (its position standard
//!   deviation in m, overriding the tracker's default).
//!
//! [`parse_mask_frame`] and [`parse_detection_frame`] never panic: invalid JSON,
//! a missing field, a non-finite or negative stamp, a non-finite position or an
//! out-of-range confidence give a [`MessageError`] that names the field.

use crate::detection::Mask;
use serde::{Deserialize, Serialize};

/// One network detection of a [`MaskFrame`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskDetection {
    /// The mask in image coordinates.
    pub mask: Mask,
    /// The network's confidence in [0, 1].
    pub confidence: f64,
    /// The network's class (0 = person for COCO models), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class_id: Option<u32>,
}

/// The network's detections on one lidar image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskFrame {
    /// Measurement time of the scan (s).
    pub stamp: f64,
    /// Image width W (columns).
    pub width: usize,
    /// Image height H (rows).
    pub height: usize,
    /// The detections (may be empty).
    pub detections: Vec<MaskDetection>,
}

/// One 2-D detection in the world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection2D {
    /// Position `[x, y]` (m).
    pub position: [f64; 2],
    /// Confidence in [0, 1] (default 1).
    #[serde(default = "one")]
    pub confidence: f64,
    /// Position standard deviation (m), if the producer knows it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// The detections of one sensor frame: the tracker's input.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DetectionFrame {
    /// Measurement time (s).
    pub stamp: f64,
    /// The detections (may be empty: nobody seen).
    pub detections: Vec<Detection2D>,
}

/// Why a message was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MessageError {
    /// Not valid JSON or not the documented shape.
    #[error("malformed message: {0}")]
    Malformed(String),
    /// A field has an invalid value.
    #[error("invalid field `{field}`: {reason}")]
    Invalid {
        /// The field path, e.g. `detections[2].position`.
        field: String,
        /// What is wrong.
        reason: &'static str,
    },
}

fn invalid(field: impl Into<String>, reason: &'static str) -> MessageError {
    MessageError::Invalid {
        field: field.into(),
        reason,
    }
}

/// Checks a stamp: finite and not negative.
pub fn validate_stamp(stamp: f64) -> Result<(), MessageError> {
    if !stamp.is_finite() {
        return Err(invalid("stamp", "not a finite number"));
    }
    if stamp < 0.0 {
        return Err(invalid("stamp", "negative"));
    }
    Ok(())
}

fn validate_confidence(c: f64, field: String) -> Result<(), MessageError> {
    if !(c.is_finite() && (0.0..=1.0).contains(&c)) {
        return Err(invalid(
            field,
            "confidence must be a finite number in [0, 1]",
        ));
    }
    Ok(())
}

impl DetectionFrame {
    /// Checks every value of the frame (see the module docs).
    pub fn validate(&self) -> Result<(), MessageError> {
        validate_stamp(self.stamp)?;
        for (i, d) in self.detections.iter().enumerate() {
            if !d.position.iter().all(|x| x.is_finite()) {
                return Err(invalid(format!("detections[{i}].position"), "not finite"));
            }
            validate_confidence(d.confidence, format!("detections[{i}].confidence"))?;
            if let Some(s) = d.sigma {
                if !(s.is_finite() && s > 0.0) {
                    return Err(invalid(
                        format!("detections[{i}].sigma"),
                        "must be a finite positive number",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl MaskFrame {
    /// Checks the stamp, the image size and the confidences (masks are checked
    /// one by one by [`crate::detection::extract_centroid`]).
    pub fn validate(&self) -> Result<(), MessageError> {
        validate_stamp(self.stamp)?;
        if self.width == 0 || self.height == 0 {
            return Err(invalid("width/height", "image size must be positive"));
        }
        for (i, d) in self.detections.iter().enumerate() {
            validate_confidence(d.confidence, format!("detections[{i}].confidence"))?;
        }
        Ok(())
    }
}

/// Parses and validates a [`DetectionFrame`] from JSON bytes.
pub fn parse_detection_frame(bytes: &[u8]) -> Result<DetectionFrame, MessageError> {
    let f: DetectionFrame =
        serde_json::from_slice(bytes).map_err(|e| MessageError::Malformed(e.to_string()))?;
    f.validate()?;
    Ok(f)
}

/// Parses and validates a [`MaskFrame`] from JSON bytes.
pub fn parse_mask_frame(bytes: &[u8]) -> Result<MaskFrame, MessageError> {
    let f: MaskFrame =
        serde_json::from_slice(bytes).map_err(|e| MessageError::Malformed(e.to_string()))?;
    f.validate()?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn documented_shapes_parse() {
        let m = br#"{"stamp": 12.30, "width": 1024, "height": 128,
            "detections": [{"mask": {"polygon": [[510.0, 40.0], [530.0, 40.0], [530.0, 90.0]]},
                            "confidence": 0.91, "class_id": 0},
                           {"mask": {"pixels": [[10, 3], [11, 3], [10, 4]]}, "confidence": 0.55}]}"#;
        let f = parse_mask_frame(m).unwrap();
        assert_eq!(f.detections.len(), 2);
        assert_eq!(f.detections[0].class_id, Some(0));
        assert!(matches!(f.detections[1].mask, Mask::Pixels(ref p) if p.len() == 3));
        let d = br#"{"stamp": 12.30, "detections": [{"position": [3.2, -1.0], "confidence": 0.9}, {"position": [0, 1], "sigma": 0.1}]}"#;
        let f = parse_detection_frame(d).unwrap();
        assert_eq!(f.detections[1].confidence, 1.0);
        assert_eq!(f.detections[1].sigma, Some(0.1));
        // Round trip.
        let s = serde_json::to_vec(&f).unwrap();
        assert_eq!(parse_detection_frame(&s).unwrap(), f);
    }

    #[test]
    fn bad_values_name_the_field() {
        let e = parse_detection_frame(br#"{"stamp": -1, "detections": []}"#).unwrap_err();
        assert!(e.to_string().contains("stamp"), "{e}");
        let e = parse_detection_frame(
            br#"{"stamp": 1, "detections": [{"position": [0, 1], "confidence": 2}]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("detections[0].confidence"), "{e}");
        let e = parse_detection_frame(br#"{"stamp": 1}"#).unwrap_err();
        assert!(matches!(e, MessageError::Malformed(_)));
        let e = parse_mask_frame(br#"{"stamp": 1, "width": 0, "height": 4, "detections": []}"#)
            .unwrap_err();
        assert!(e.to_string().contains("width"), "{e}");
        // JSON has no NaN; a huge exponent overflows to an error, not a panic.
        assert!(parse_detection_frame(br#"{"stamp": 1e999, "detections": []}"#).is_err());
        let f = DetectionFrame {
            stamp: 1.0,
            detections: vec![Detection2D {
                position: [f64::NAN, 0.0],
                confidence: 1.0,
                sigma: None,
            }],
        };
        assert!(f.validate().unwrap_err().to_string().contains("position"));
    }

    proptest! {
        /// Arbitrary bytes never panic the parsers.
        #[test]
        fn parsers_never_panic_on_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let _ = parse_detection_frame(&bytes);
            let _ = parse_mask_frame(&bytes);
        }

        /// Arbitrary values in a well-formed document: accepted frames are valid.
        #[test]
        fn accepted_frames_are_valid(stamp in any::<f64>(), x in any::<f64>(), y in any::<f64>(), c in any::<f64>()) {
            let doc = format!(r#"{{"stamp": {stamp:e}, "detections": [{{"position": [{x:e}, {y:e}], "confidence": {c:e}}}]}}"#);
            if let Ok(f) = parse_detection_frame(doc.as_bytes()) {
                prop_assert!(f.stamp.is_finite() && f.stamp >= 0.0);
                prop_assert!(f.detections[0].position.iter().all(|v| v.is_finite()));
                prop_assert!((0.0..=1.0).contains(&f.detections[0].confidence));
            }
        }

        /// Structured-but-wrong JSON documents never panic either.
        #[test]
        fn parsers_never_panic_on_json_like(s in r#"\{"stamp": ?-?[0-9e.]{0,6}, "(width|height|detections)": ?(\[|\{|[0-9]{1,3}).{0,40}"#) {
            let _ = parse_detection_frame(s.as_bytes());
            let _ = parse_mask_frame(s.as_bytes());
        }
    }
}
