//! PNG copies of the SVG figures, for documents and slides: the SVG text
//! rasterised by resvg (pure Rust) with the DejaVu Sans font bundled in the
//! binary, so the figures look the same on a machine without any fonts.

use resvg::tiny_skia::{Color, Pixmap, Transform};
use resvg::usvg::{fontdb, Options, Tree};
use std::sync::{Arc, OnceLock};

/// Pixels per SVG unit: 1.5 gives figures sharp enough for slides.
const SCALE: f32 = 1.5;

fn fonts() -> Arc<fontdb::Database> {
    static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// The PNG image of an SVG document, on a white background.
pub fn png_from_svg(svg: &str) -> Result<Vec<u8>, String> {
    let opts = Options { fontdb: fonts(), font_family: "DejaVu Sans".into(), ..Options::default() };
    let tree = Tree::from_str(svg, &opts).map_err(|e| format!("SVG: {e}"))?;
    let size = tree.size();
    let (w, h) = ((size.width() * SCALE).ceil() as u32, (size.height() * SCALE).ceil() as u32);
    let mut pixmap = Pixmap::new(w.max(1), h.max(1)).ok_or_else(|| format!("no {w} x {h} image"))?;
    pixmap.fill(Color::WHITE);
    resvg::render(&tree, Transform::from_scale(SCALE, SCALE), &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| format!("PNG: {e}"))
}

/// The PNG file that goes beside an output file, when it is an SVG figure.
pub fn companion(name: &str, bytes: &[u8]) -> Option<Result<(String, Vec<u8>), String>> {
    let stem = name.strip_suffix(".svg")?;
    let svg = match std::str::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => return Some(Err(format!("{name}: {e}"))),
    };
    Some(png_from_svg(svg).map(|png| (format!("{stem}.png"), png)).map_err(|e| format!("{name}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A red square with a label: the PNG has the SVG's size times the scale,
    /// red pixels inside the square, white outside, and dark text pixels.
    #[test]
    fn rasterises_shapes_and_text() {
        let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="50">
            <rect x="0" y="0" width="20" height="20" fill="#ff0000"/>
            <text x="40" y="35" font-family="sans-serif" font-size="20" fill="#000000">Omega</text></svg>"##;
        let png = png_from_svg(svg).unwrap();
        let img = Pixmap::decode_png(&png).unwrap();
        assert_eq!((img.width(), img.height()), (150, 75));
        let px = |x: u32, y: u32| img.pixel(x, y).unwrap();
        assert_eq!((px(10, 10).red(), px(10, 10).green()), (255, 0));
        assert_eq!((px(145, 5).red(), px(145, 5).green(), px(145, 5).blue()), (255, 255, 255));
        let dark = (55..150).flat_map(|x| (30..75).map(move |y| (x, y))).filter(|&(x, y)| px(x, y).red() < 100).count();
        assert!(dark > 60, "the label was not drawn ({dark} dark pixels)");
    }
}
