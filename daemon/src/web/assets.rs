//! The page's files, embedded in the binary (`include_str!`: no CDN, nothing fetched at
//! run time), and the optional geo-referenced background image: a PNG or JPEG with
//! pMarineViewer's `.info` file beside it (`lat_north`, `lat_south`, `lon_east`,
//! `lon_west`, and optionally `datum_lat`/`datum_lon`), placed on the map in local metres
//! through the mission's datum (or the file's own when the mission has none).
//!
//! The page is plain HTML, CSS and JavaScript written for this project (`web/assets/`):
//! a canvas map, no framework, so there is nothing to vendor and nothing to build.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::geodesy::Geodesy;

/// `index.html`.
pub const INDEX_HTML: &str = include_str!("assets/index.html");
/// `app.js`.
pub const APP_JS: &str = include_str!("assets/app.js");
/// `style.css`.
pub const STYLE_CSS: &str = include_str!("assets/style.css");

/// Errors loading the background.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The `.info` file lacks a key or has a bad value.
    #[error("{path}: line {line}: {reason}")]
    Info {
        /// The file.
        path: PathBuf,
        /// The line at fault (0: the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The image is neither PNG nor JPEG.
    #[error("{0}: not a PNG or JPEG image")]
    Format(PathBuf),
}

/// The corners of a background image, from its `.info` file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageInfo {
    /// North edge latitude.
    pub lat_north: f64,
    /// South edge latitude.
    pub lat_south: f64,
    /// East edge longitude.
    pub lon_east: f64,
    /// West edge longitude.
    pub lon_west: f64,
    /// The file's datum, if it gives one.
    pub datum: Option<(f64, f64)>,
}

/// Parse a pMarineViewer `.info` file (`key = value` lines; `//` comments).
pub fn parse_info(text: &str, path: &Path) -> Result<ImageInfo, ImageError> {
    let err = |line: usize, reason: String| ImageError::Info {
        path: path.to_owned(),
        line,
        reason,
    };
    let mut vals: [Option<f64>; 6] = [None; 6];
    const KEYS: [&str; 6] = [
        "lat_north",
        "lat_south",
        "lon_east",
        "lon_west",
        "datum_lat",
        "datum_lon",
    ];
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split("//").next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            continue;
        };
        let k = k.trim().to_ascii_lowercase();
        if let Some(slot) = KEYS.iter().position(|x| *x == k) {
            let d: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|d: &f64| d.is_finite())
                .ok_or_else(|| err(i + 1, format!("`{k}`: `{}` is not a number", v.trim())))?;
            vals[slot] = Some(d);
        }
    }
    let need = |i: usize| vals[i].ok_or_else(|| err(0, format!("no `{}`", KEYS[i])));
    let info = ImageInfo {
        lat_north: need(0)?,
        lat_south: need(1)?,
        lon_east: need(2)?,
        lon_west: need(3)?,
        datum: vals[4].zip(vals[5]),
    };
    if !(info.lat_north > info.lat_south && info.lon_east > info.lon_west) {
        return Err(err(0, "north must be above south and east of west".into()));
    }
    Ok(info)
}

/// The background as the page places it: the image's URL and its edges in local metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Background {
    /// Where the page fetches it.
    pub url: &'static str,
    /// West edge x.
    pub west: f64,
    /// East edge x.
    pub east: f64,
    /// South edge y.
    pub south: f64,
    /// North edge y.
    pub north: f64,
}

/// A background loaded for serving.
#[derive(Debug, Clone)]
pub struct Image {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// `image/png` or `image/jpeg`.
    pub mime: &'static str,
    /// Where it goes.
    pub placed: Background,
}

/// Load `image` and its `.info` file and place it with `datum` (else the file's datum).
pub fn load_image(image: &Path, info: &Path, datum: Option<&Geodesy>) -> Result<Image, ImageError> {
    let bytes = std::fs::read(image).map_err(|source| ImageError::Io {
        path: image.to_owned(),
        source,
    })?;
    let mime = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        "image/png"
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        "image/jpeg"
    } else {
        return Err(ImageError::Format(image.to_owned()));
    };
    let text = std::fs::read_to_string(info).map_err(|source| ImageError::Io {
        path: info.to_owned(),
        source,
    })?;
    let i = parse_info(&text, info)?;
    let own;
    let g = match (datum, i.datum) {
        (Some(g), _) => g,
        (None, Some((lat, lon))) => {
            own = Geodesy::new(lat, lon).map_err(|e| ImageError::Info {
                path: info.to_owned(),
                line: 0,
                reason: format!("datum: {e}"),
            })?;
            &own
        }
        (None, None) => {
            return Err(ImageError::Info {
                path: info.to_owned(),
                line: 0,
                reason: "no datum: the mission has no LatOrigin/LongOrigin and the file no datum_lat/datum_lon".into(),
            })
        }
    };
    let (west, north) = g.latlon_to_local(i.lat_north, i.lon_west);
    let (east, south) = g.latlon_to_local(i.lat_south, i.lon_east);
    Ok(Image {
        bytes,
        mime,
        placed: Background {
            url: "/image",
            west,
            east,
            south,
            north,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn info_files() {
        let p = Path::new("forrest19.info");
        let i = parse_info(
            "lat_north = 43.826105\nlat_south = 43.822142\nlon_east  = -70.326919\n// c\nlon_west  = -70.332412\ndatum_lat = 43.824000\ndatum_lon = -70.330000\n",
            p,
        )
        .unwrap();
        assert_eq!(i.lat_north, 43.826105);
        assert_eq!(i.datum, Some((43.824, -70.33)));
        let e = parse_info("lat_north = x\n", p).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("lat_north"), "{e}");
        assert!(parse_info("lat_north = 1\n", p).is_err());
        assert!(parse_info(
            "lat_north = 1\nlat_south = 2\nlon_east = 3\nlon_west = 2\n",
            p
        )
        .is_err());
    }

    #[test]
    fn places_an_image_with_the_datum() {
        let d = std::env::temp_dir().join(format!("backseat-img-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let img = d.join("m.png");
        std::fs::write(&img, b"\x89PNG\r\n\x1a\nrest").unwrap();
        let info = d.join("m.info");
        std::fs::write(
            &info,
            "lat_north = 43.826105\nlat_south = 43.822142\nlon_east = -70.326919\nlon_west = -70.332412\n",
        )
        .unwrap();
        let g = Geodesy::new(43.8253, -70.3304).unwrap();
        let i = load_image(&img, &info, Some(&g)).unwrap();
        assert_eq!(i.mime, "image/png");
        let b = &i.placed;
        assert!(
            b.west < 0.0 && b.east > 0.0 && b.south < 0.0 && b.north > 0.0,
            "{b:?}"
        );
        // About 440 m each way (0.0055° of longitude at 43.8° N, 0.004° of latitude).
        assert!((b.east - b.west - 440.0).abs() < 15.0, "{b:?}");
        assert!((b.north - b.south - 440.0).abs() < 15.0, "{b:?}");
        assert!(load_image(&img, &info, None).is_err(), "no datum at all");
        std::fs::write(&img, b"GIF89a").unwrap();
        assert!(matches!(
            load_image(&img, &info, Some(&g)),
            Err(ImageError::Format(_))
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
