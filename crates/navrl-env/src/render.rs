//! Shared drawing helpers for environment pictures, on [`plotters`].
//!
//! Environments draw themselves (as Gymnasium environments `render`); these helpers keep the
//! pictures consistent: one bundled font (DejaVu Sans, so text works on machines without system
//! fonts), the image format chosen by file extension, and atomic writes (a picture is drawn to a
//! temporary file beside the target and renamed into place, so a reader never sees half a file).

use std::io;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The bundled DejaVu Sans font (its licence is `assets/fonts/DejaVuSans.LICENSE`).
pub const FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The font family name under which [`register_fonts`] registers the bundled font.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the bundled font with plotters under [`FONT_FAMILY`] (normal and bold).
/// Idempotent and cheap after the first call; call it before drawing any text.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            plotters::style::FontStyle::Normal,
            plotters::style::FontStyle::Bold,
        ] {
            // The bytes are a valid TrueType font compiled into the binary, so this cannot fail
            // at run time unless the bundled file itself is broken (caught by the tests).
            if plotters::style::register_font(FONT_FAMILY, style, FONT_BYTES).is_err() {
                debug_assert!(false, "bundled font failed to load");
            }
        }
    });
}

/// An image file format, chosen from a path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// Portable Network Graphics (`.png`).
    Png,
    /// Scalable Vector Graphics (`.svg`).
    Svg,
}

impl ImageFormat {
    /// The format named by `path`'s extension (`png` or `svg`, any case).
    pub fn from_path(path: &Path) -> io::Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "{}: unknown picture format (use a .png or .svg file name)",
                    path.display()
                ),
            )),
        }
    }
}

/// Writes a file atomically: `write` receives a temporary path in the same folder (with the
/// same extension, so format detection works) and must create the file there; it is then
/// renamed to `path`. On error the temporary file is removed.
pub fn write_atomically<E>(path: &Path, write: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E>
where
    E: From<io::Error>,
{
    let tmp = temp_path(path);
    match write(&tmp) {
        Ok(()) => {
            std::fs::rename(&tmp, path).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                E::from(io::Error::new(
                    e.kind(),
                    format!("renaming into {}: {e}", path.display()),
                ))
            })?;
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}{ext}", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn format_from_extension() {
        assert_eq!(
            ImageFormat::from_path(Path::new("a/b.PNG")).unwrap(),
            ImageFormat::Png
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("b.svg")).unwrap(),
            ImageFormat::Svg
        );
        assert!(ImageFormat::from_path(Path::new("b.jpg")).is_err());
    }

    #[test]
    fn text_renders_with_bundled_font_and_write_is_atomic() {
        register_fonts();
        let dir = std::env::temp_dir().join(format!("navrl-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("t.png");
        write_atomically::<Box<dyn std::error::Error>>(&out, |tmp| {
            let root = BitMapBackend::new(tmp, (64, 32)).into_drawing_area();
            root.fill(&WHITE)?;
            root.draw(&Text::new("navrl", (2, 2), (FONT_FAMILY, 14).into_font()))?;
            root.present()?;
            Ok(())
        })
        .unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
