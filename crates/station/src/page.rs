//! The page, embedded in the binary: `index.html`, `app.js`, `style.css`, and three.js r170
//! (`assets/vendor/`, MIT; see its README there) so that the station needs nothing but cargo.

/// `index.html`.
pub const INDEX_HTML: &str = include_str!("../assets/index.html");
/// `app.js` (the page's code: scene, inputs, charts; an ES module importing three.js).
pub const APP_JS: &str = include_str!("../assets/app.js");
/// `style.css`.
pub const STYLE_CSS: &str = include_str!("../assets/style.css");
/// three.js r170, `build/three.module.min.js` of the npm package `three@0.170.0`.
pub const THREE_JS: &[u8] = include_bytes!("../assets/vendor/three.module.min.js");
/// three.js's licence (MIT).
pub const THREE_LICENSE: &str = include_str!("../assets/vendor/three-LICENSE.txt");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vendored_three_is_r170_with_its_licence() {
        let head = std::str::from_utf8(&THREE_JS[..400]).unwrap();
        assert!(
            head.contains("Copyright 2010-2024 Three.js Authors"),
            "{head}"
        );
        assert!(head.contains("const t=\"170\""), "{head}");
        assert!(THREE_LICENSE.contains("The MIT License"));
        // The page imports exactly the vendored module.
        assert!(APP_JS.contains("from \"/vendor/three.module.min.js\""));
    }
}
