//! Depth frames and the crop-to-object preprocessing of section IV-A.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// One depth image with its object mask, row-major (`index = v · width + u`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthFrame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Camera-axis depth in metres (REP 117); `NaN` where there is no return.
    pub depth: Vec<f32>,
    /// 255 where the garment is the nearest surface and the depth is valid, 0 elsewhere.
    pub mask: Vec<u8>,
}

impl DepthFrame {
    /// A frame with no returns.
    pub fn empty(width: usize, height: usize) -> Self {
        DepthFrame {
            width,
            height,
            depth: vec![f32::NAN; width * height],
            mask: vec![0; width * height],
        }
    }

    /// A `width × height` frame of zeros, for a renderer to overwrite (`calloc`-backed: the
    /// pages are first touched by the renderer's own writes).
    pub(crate) fn zeroed(width: usize, height: usize) -> Self {
        DepthFrame {
            width,
            height,
            depth: vec![0.0; width * height],
            mask: vec![0; width * height],
        }
    }

    /// Makes this a `width × height` frame for a renderer to overwrite: kept as it is when it
    /// already is one (its buffers are reused), reallocated otherwise.
    pub(crate) fn reshape(&mut self, width: usize, height: usize) {
        let n = width * height;
        if self.width != width
            || self.height != height
            || self.depth.len() != n
            || self.mask.len() != n
        {
            *self = DepthFrame::zeroed(width, height);
        }
    }

    /// Checks that the buffers have `width × height` entries.
    pub fn validate(&self) -> Result<()> {
        let expected = self.width.checked_mul(self.height);
        if expected != Some(self.depth.len()) || expected != Some(self.mask.len()) {
            return Err(Error::FrameSize {
                width: self.width,
                height: self.height,
                expected: expected.unwrap_or(usize::MAX),
                depth_len: self.depth.len(),
                mask_len: self.mask.len(),
            });
        }
        Ok(())
    }

    /// Number of pixels with a valid depth.
    pub fn valid_count(&self) -> usize {
        self.depth.iter().filter(|d| !d.is_nan()).count()
    }
}

/// A frame cropped to the object's bounding box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crop {
    /// Left column of the crop in the full frame.
    pub x0: usize,
    /// Top row of the crop in the full frame.
    pub y0: usize,
    /// Crop width in pixels.
    pub width: usize,
    /// Crop height in pixels.
    pub height: usize,
    /// Depth of the crop, row-major, metres, `NaN` for no return.
    pub depth: Vec<f32>,
    /// Mask of the crop, 255 on the object.
    pub mask: Vec<u8>,
}

/// Crops `frame` to the bounding box of its object mask grown by `margin_px` on every side
/// (clipped to the image), so that the object sits in the centre of the crop (section IV-A:
/// "we crop the original depth images in terms of the position of the object"). Returns `None`
/// when the mask is empty or the frame's buffers do not match its size.
pub fn crop_to_mask(frame: &DepthFrame, margin_px: usize) -> Option<Crop> {
    frame.validate().ok()?;
    let (w, h) = (frame.width, frame.height);
    let (mut x_min, mut x_max, mut y_min, mut y_max) = (usize::MAX, 0, usize::MAX, 0);
    for y in 0..h {
        let row = &frame.mask[y * w..(y + 1) * w];
        let Some(first) = row.iter().position(|&m| m != 0) else {
            continue;
        };
        let last = row.iter().rposition(|&m| m != 0).unwrap_or(first);
        x_min = x_min.min(first);
        x_max = x_max.max(last);
        y_min = y_min.min(y);
        y_max = y;
    }
    if x_min == usize::MAX {
        return None;
    }
    let x0 = x_min.saturating_sub(margin_px);
    let y0 = y_min.saturating_sub(margin_px);
    let x1 = (x_max.saturating_add(margin_px)).min(w - 1);
    let y1 = (y_max.saturating_add(margin_px)).min(h - 1);
    let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut depth = Vec::with_capacity(cw * ch);
    let mut mask = Vec::with_capacity(cw * ch);
    for y in y0..=y1 {
        depth.extend_from_slice(&frame.depth[y * w + x0..=y * w + x1]);
        mask.extend_from_slice(&frame.mask[y * w + x0..=y * w + x1]);
    }
    Some(Crop {
        x0,
        y0,
        width: cw,
        height: ch,
        depth,
        mask,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_boxes_the_mask_with_margin() {
        let mut f = DepthFrame::empty(20, 10);
        for (x, y) in [(5, 3), (9, 6), (7, 4)] {
            f.mask[y * 20 + x] = 255;
            f.depth[y * 20 + x] = 1.0 + x as f32;
        }
        let c = crop_to_mask(&f, 2).unwrap();
        assert_eq!((c.x0, c.y0, c.width, c.height), (3, 1, 9, 8));
        assert_eq!(c.mask[(3 - 1) * 9 + (5 - 3)], 255);
        assert_eq!(c.depth[(6 - 1) * 9 + (9 - 3)], 10.0);
        assert_eq!(c.mask.iter().filter(|&&m| m != 0).count(), 3);
        // The margin is clipped at the image border.
        let c = crop_to_mask(&f, 100).unwrap();
        assert_eq!((c.x0, c.y0, c.width, c.height), (0, 0, 20, 10));
        assert_eq!(c.depth.len(), 200);
    }

    #[test]
    fn crop_of_empty_or_malformed_frame_is_none() {
        assert!(crop_to_mask(&DepthFrame::empty(4, 4), 1).is_none());
        let mut f = DepthFrame::empty(4, 4);
        f.mask[5] = 255;
        f.depth.pop();
        assert!(crop_to_mask(&f, 1).is_none());
        assert!(matches!(f.validate(), Err(Error::FrameSize { .. })));
    }
}
