//! The film: per-pixel sums of radiance samples (box pixel filter, as Mitsuba's `box`
//! rfilter and the course model), their squares for the standard error of each pixel,
//! and output as OpenEXR (linear RGB float) and PNG (sRGB, with an exposure).
//!
//! # Determinism
//! Rendering threads fill [`Film`]s of their own tiles; [`Film::merge_tile`] copies a
//! tile's pixels into place, so the image is the same whatever the thread count and
//! order (no floating-point sums across threads).

use std::path::Path;

use exr::meta::attribute::{AttributeValue, Text};
use exr::prelude::*;

/// A rectangle of pixels `[x0, x0 + width) x [y0, y0 + height)` (raster: y down).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelBounds {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

/// Sums of samples over a rectangle of pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Film {
    bounds: PixelBounds,
    sum: Vec<[f64; 3]>,
    sum_sq: Vec<[f64; 3]>,
    count: Vec<u32>,
    /// Samples with a NaN or infinite channel (counted as 0; see [`Film::add_sample`]).
    non_finite: u64,
}

/// What an image file records about the render that made it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RenderInfo {
    /// Samples per pixel.
    pub spp: u32,
    pub seconds: f64,
    pub integrator: String,
    pub seed: u64,
    /// The sampler (`independent` or `sobol`).
    pub sampler: String,
    /// The scene file.
    pub scene: String,
    /// What `render --auto` chose, if it ran (`microscatterAuto` in the EXR header).
    pub auto: Option<String>,
    /// How colour was transported: `rgb`, or the spectral passes of the media
    /// (`microscatterColor` in the EXR header; empty means not recorded).
    pub color: String,
}

pub use microscatter::colorimetry::srgb_encode;

impl Film {
    /// An empty film over `bounds`.
    pub fn new(bounds: PixelBounds) -> Film {
        let n = bounds.width as usize * bounds.height as usize;
        Film {
            bounds,
            sum: vec![[0.0; 3]; n],
            sum_sq: vec![[0.0; 3]; n],
            count: vec![0; n],
            non_finite: 0,
        }
    }

    /// How many samples had a NaN or infinite channel (an integrator bug the renderer
    /// reports instead of hiding).
    pub fn non_finite_samples(&self) -> u64 {
        self.non_finite
    }

    /// An empty full image of `width x height` pixels.
    pub fn full(width: u32, height: u32) -> Film {
        Film::new(PixelBounds {
            x0: 0,
            y0: 0,
            width,
            height,
        })
    }

    pub fn bounds(&self) -> PixelBounds {
        self.bounds
    }

    fn index(&self, x: u32, y: u32) -> usize {
        debug_assert!(x >= self.bounds.x0 && y >= self.bounds.y0);
        (y - self.bounds.y0) as usize * self.bounds.width as usize + (x - self.bounds.x0) as usize
    }

    /// Add one radiance sample to pixel `(x, y)` (absolute raster coordinates inside
    /// the bounds). A sample with a non-finite channel is an integrator bug: it counts
    /// as 0, so one bad path cannot blank a pixel, and is counted in
    /// [`Film::non_finite_samples`] for the renderer to report.
    pub fn add_sample(&mut self, x: u32, y: u32, rgb: [f64; 3]) {
        let k = self.index(x, y);
        let rgb = if rgb.iter().all(|v| v.is_finite()) {
            rgb
        } else {
            self.non_finite += 1;
            [0.0; 3]
        };
        for (c, v) in rgb.into_iter().enumerate() {
            self.sum[k][c] += v;
            self.sum_sq[k][c] += v * v;
        }
        self.count[k] += 1;
    }

    /// Copy the pixels of `tile` (a film over a sub-rectangle) into this film.
    pub fn merge_tile(&mut self, tile: &Film) {
        let b = tile.bounds;
        for y in b.y0..b.y0 + b.height {
            for x in b.x0..b.x0 + b.width {
                let (k, t) = (self.index(x, y), tile.index(x, y));
                self.sum[k] = tile.sum[t];
                self.sum_sq[k] = tile.sum_sq[t];
                self.count[k] = tile.count[t];
            }
        }
        self.non_finite += tile.non_finite;
    }

    /// Add the samples of `other` (a film over the same bounds) to this film's, pixel
    /// by pixel: the two renders become one (the passes of a spectral render).
    ///
    /// # Panics
    /// If the bounds differ.
    pub fn accumulate(&mut self, other: &Film) {
        assert_eq!(
            self.bounds, other.bounds,
            "accumulate: films of different bounds"
        );
        for k in 0..self.sum.len() {
            for c in 0..3 {
                self.sum[k][c] += other.sum[k][c];
                self.sum_sq[k][c] += other.sum_sq[k][c];
            }
            self.count[k] += other.count[k];
        }
        self.non_finite += other.non_finite;
    }

    /// The mean radiance of pixel `(x, y)` (0 without samples).
    pub fn mean(&self, x: u32, y: u32) -> [f64; 3] {
        let k = self.index(x, y);
        let n = self.count[k].max(1) as f64;
        self.sum[k].map(|s| s / n)
    }

    /// The standard error of the mean of pixel `(x, y)`, per channel.
    pub fn standard_error(&self, x: u32, y: u32) -> [f64; 3] {
        let k = self.index(x, y);
        let n = self.count[k] as f64;
        if n < 2.0 {
            return [0.0; 3];
        }
        std::array::from_fn(|c| {
            let mean = self.sum[k][c] / n;
            let var = (self.sum_sq[k][c] / n - mean * mean).max(0.0) * n / (n - 1.0);
            (var / n).sqrt()
        })
    }

    /// The mean image, row-major from the top row.
    pub fn pixels(&self) -> Vec<[f64; 3]> {
        let b = self.bounds;
        (b.y0..b.y0 + b.height)
            .flat_map(|y| (b.x0..b.x0 + b.width).map(move |x| (x, y)))
            .map(|(x, y)| self.mean(x, y))
            .collect()
    }

    /// Write the mean image as OpenEXR: channels R, G, B as 32-bit floats (linear
    /// Rec. 709 / sRGB primaries), with `spp`, `renderTimeSeconds`, `integrator`,
    /// `seed`, `scene` and `software` in the header. With `standard_error`, also the
    /// per-pixel standard error as a second layer `stderr` (for `microscatter diff`).
    pub fn write_exr(
        &self,
        path: &Path,
        info: &RenderInfo,
        standard_error: bool,
    ) -> std::result::Result<(), String> {
        let (w, h) = (self.bounds.width as usize, self.bounds.height as usize);
        let mut attributes = LayerAttributes::named("");
        attributes.software_name = Some(Text::from(
            format!("microscatter {}", env!("CARGO_PKG_VERSION")).as_str(),
        ));
        let other = &mut attributes.other;
        other.insert(Text::from("spp"), AttributeValue::I32(info.spp as i32));
        other.insert(
            Text::from("renderTimeSeconds"),
            AttributeValue::F64(info.seconds),
        );
        other.insert(
            Text::from("integrator"),
            AttributeValue::Text(Text::from(info.integrator.as_str())),
        );
        other.insert(
            Text::from("seed"),
            AttributeValue::Text(Text::from(info.seed.to_string().as_str())),
        );
        if !info.sampler.is_empty() {
            other.insert(
                Text::from("sampler"),
                AttributeValue::Text(Text::from(info.sampler.as_str())),
            );
        }
        other.insert(
            Text::from("scene"),
            AttributeValue::Text(Text::from(info.scene.as_str())),
        );
        if let Some(auto) = &info.auto {
            other.insert(
                Text::from("microscatterAuto"),
                AttributeValue::Text(Text::from(auto.as_str())),
            );
        }
        if !info.color.is_empty() {
            other.insert(
                Text::from("microscatterColor"),
                AttributeValue::Text(Text::from(info.color.as_str())),
            );
        }
        let mean = self.pixels();
        let channel = |values: &[[f64; 3]], c: usize, name: &str| {
            AnyChannel::new(
                name,
                FlatSamples::F32(values.iter().map(|p| p[c] as f32).collect()),
            )
        };
        let rgb = |values: &[[f64; 3]]| {
            AnyChannels::sort(smallvec::smallvec![
                channel(values, 2, "B"),
                channel(values, 1, "G"),
                channel(values, 0, "R"),
            ])
        };
        let main = Layer::new((w, h), attributes, Encoding::SMALL_LOSSLESS, rgb(&mean));
        let result = if standard_error {
            let b = self.bounds;
            let se: Vec<[f64; 3]> = (b.y0..b.y0 + b.height)
                .flat_map(|y| (b.x0..b.x0 + b.width).map(move |x| (x, y)))
                .map(|(x, y)| self.standard_error(x, y))
                .collect();
            let se_layer = Layer::new(
                (w, h),
                LayerAttributes::named("stderr"),
                Encoding::SMALL_LOSSLESS,
                rgb(&se),
            );
            Image::from_layers(
                ImageAttributes::new(IntegerBounds::from_dimensions((w, h))),
                smallvec::smallvec![main, se_layer],
            )
            .write()
            .to_file(path)
        } else {
            Image::from_layer(main).write().to_file(path)
        };
        result.map_err(|e| format!("writing {}: {e}", path.display()))
    }

    /// Write the mean image as an 8-bit sRGB PNG, scaled by `2^exposure_stops` and
    /// clipped to [0, 1].
    pub fn write_png(&self, path: &Path, exposure_stops: f64) -> std::result::Result<(), String> {
        let scale = exposure_stops.exp2();
        let bytes: Vec<u8> = self
            .pixels()
            .iter()
            .flat_map(|p| p.map(|v| (srgb_encode(v * scale) * 255.0 + 0.5) as u8))
            .collect();
        let file =
            std::fs::File::create(path).map_err(|e| format!("writing {}: {e}", path.display()))?;
        let mut encoder = png::Encoder::new(
            std::io::BufWriter::new(file),
            self.bounds.width,
            self.bounds.height,
        );
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        encoder
            .add_text_chunk(
                "Software".into(),
                format!("microscatter {}", env!("CARGO_PKG_VERSION")),
            )
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
        let mut writer = encoder
            .write_header()
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
        writer
            .write_image_data(&bytes)
            .map_err(|e| format!("writing {}: {e}", path.display()))
    }
}

/// An RGB float image read back from OpenEXR (for `diff` and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    /// Row-major from the top row.
    pub pixels: Vec<[f32; 3]>,
}

/// Read the first RGB layer of an OpenEXR file.
pub fn read_exr_rgb(path: &Path) -> std::result::Result<RgbImage, String> {
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| RgbImage {
            width: resolution.width(),
            height: resolution.height(),
            pixels: vec![[0.0; 3]; resolution.width() * resolution.height()],
        },
        |img: &mut RgbImage, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            img.pixels[pos.y() * img.width + pos.x()] = [r, g, b];
        },
    )
    .map_err(|e| format!("reading {}: {e}", path.display()))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// Every layer of an OpenEXR file that has R, G and B channels, with its name (the
/// unnamed main layer is `""`): the mean image and, for files written with
/// [`Film::write_exr`]'s standard error, the `stderr` layer.
pub fn read_exr_layers(path: &Path) -> std::result::Result<Vec<(String, RgbImage)>, String> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| format!("reading {}: {e}", path.display()))?;
    let mut layers = Vec::new();
    for layer in &image.layer_data {
        let (width, height) = (layer.size.width(), layer.size.height());
        let find = |name: &str| {
            layer
                .channel_data
                .list
                .iter()
                .find(|c| c.name.to_string() == name)
                .map(|c| c.sample_data.values_as_f32().collect::<Vec<f32>>())
        };
        let (Some(r), Some(g), Some(b)) = (find("R"), find("G"), find("B")) else {
            continue;
        };
        let pixels = (0..width * height).map(|k| [r[k], g[k], b[k]]).collect();
        let name = layer
            .attributes
            .layer_name
            .as_ref()
            .map_or(String::new(), Text::to_string);
        layers.push((
            name,
            RgbImage {
                width,
                height,
                pixels,
            },
        ));
    }
    if layers.is_empty() {
        return Err(format!(
            "{}: no layer with R, G and B channels",
            path.display()
        ));
    }
    Ok(layers)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("microscatter-film-{}-{name}", std::process::id()))
    }

    #[test]
    fn means_and_standard_errors_of_pixels() {
        let mut f = Film::full(2, 1);
        for v in [1.0, 2.0, 3.0, 4.0] {
            f.add_sample(1, 0, [v, 2.0 * v, 0.0]);
        }
        assert_eq!(f.mean(1, 0), [2.5, 5.0, 0.0]);
        assert_eq!(f.mean(0, 0), [0.0; 3]);
        f.add_sample(0, 0, [f64::NAN, 1.0, 1.0]);
        assert_eq!((f.mean(0, 0), f.non_finite_samples()), ([0.0; 3], 1));
        // Sample variance 5/3, standard error sqrt(5/12).
        let se = f.standard_error(1, 0);
        assert!((se[0] - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!((se[1] - 2.0 * (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn tiles_merge_into_place() {
        let mut full = Film::full(4, 3);
        let mut tile = Film::new(PixelBounds {
            x0: 2,
            y0: 1,
            width: 2,
            height: 2,
        });
        tile.add_sample(3, 2, [1.0, 2.0, 3.0]);
        full.merge_tile(&tile);
        assert_eq!(full.mean(3, 2), [1.0, 2.0, 3.0]);
        assert_eq!(full.pixels()[2 * 4 + 3], [1.0, 2.0, 3.0]);
    }

    #[test]
    fn exr_round_trip_keeps_values_and_png_is_srgb() {
        let mut f = Film::full(3, 2);
        for y in 0..2 {
            for x in 0..3 {
                f.add_sample(x, y, [x as f64 * 0.25, y as f64 * 0.5, 1.5]);
                f.add_sample(x, y, [x as f64 * 0.25, y as f64 * 0.5, 2.5]);
            }
        }
        let path = temp("round.exr");
        let info = RenderInfo {
            spp: 2,
            seconds: 0.5,
            integrator: "path".into(),
            seed: 7,
            sampler: "independent".into(),
            scene: "test".into(),
            auto: Some("auto, tolerance 5.0 %: volpath".into()),
            color: "rgb".into(),
        };
        f.write_exr(&path, &info, true).unwrap();
        let back = read_exr_rgb(&path).unwrap();
        assert_eq!((back.width, back.height), (3, 2));
        assert_eq!(back.pixels[3 + 2], [0.5, 0.5, 2.0]);
        let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let header = &meta.headers[0];
        assert_eq!(
            header.own_attributes.other.get(&Text::from("spp")),
            Some(&AttributeValue::I32(2))
        );
        assert_eq!(
            header
                .own_attributes
                .other
                .get(&Text::from("microscatterAuto")),
            Some(&AttributeValue::Text(Text::from(
                "auto, tolerance 5.0 %: volpath"
            )))
        );
        assert_eq!(
            header
                .own_attributes
                .other
                .get(&Text::from("microscatterColor")),
            Some(&AttributeValue::Text(Text::from("rgb")))
        );
        assert_eq!(meta.headers.len(), 2, "mean and standard-error layers");
        let layers = read_exr_layers(&path).unwrap();
        assert_eq!(layers.len(), 2);
        assert_eq!(layers[1].0, "stderr");
        // Pixel (2, 1): samples 1.5 and 2.5 in blue: standard error 0.5.
        assert_eq!(layers[1].1.pixels[3 + 2], [0.0, 0.0, 0.5]);
        std::fs::remove_file(&path).unwrap();

        assert!((srgb_encode(0.5) - 0.735_357).abs() < 1e-6);
        assert_eq!(srgb_encode(-1.0), 0.0);
        let png_path = temp("image.png");
        f.write_png(&png_path, 0.0).unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(&png_path).unwrap(),
        ));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        // Pixel (2, 1): linear 0.5, 0.5, 2 -> sRGB 188, 188, 255.
        assert_eq!(&buf[(3 + 2) * 3..(3 + 2) * 3 + 3], &[188, 188, 255]);
        std::fs::remove_file(&png_path).unwrap();
    }
}
