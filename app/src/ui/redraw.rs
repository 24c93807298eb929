//! How often new data is drawn. 100 Hz data need not be drawn 100 times a second; on a
//! software renderer (Mesa's llvmpipe or lavapipe, a VM, a remote desktop) every frame costs
//! tens of milliseconds of CPU, so the automatic pace is lower there.

use egui::Ui;

/// Redraws a second for new data on a GPU, unless the user chose otherwise.
pub const GPU_HZ: f64 = 30.0;
/// The same on a software renderer: about 45 ms of CPU per 1280×800 frame there, so 10 frames
/// a second keep the window near half a core while it follows the robot.
pub const SOFTWARE_HZ: f64 = 10.0;

/// The redraw pace: the user's choice if any, otherwise what suits the renderer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Redraw {
    /// Set by the user (and remembered); `None` follows the renderer.
    pub chosen_hz: Option<f64>,
    /// The renderer's name when it draws on the CPU, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub software: Option<String>,
}

impl Redraw {
    pub fn hz(&self) -> f64 {
        self.chosen_hz.unwrap_or(if self.software.is_some() { SOFTWARE_HZ } else { GPU_HZ })
    }
}

/// Whether a renderer's name says it draws on the CPU (GL_RENDERER, or a wgpu adapter's name).
pub fn is_software(renderer: &str) -> bool {
    let r = renderer.to_ascii_lowercase();
    ["llvmpipe", "lavapipe", "softpipe", "swiftshader", "software rasterizer", "swrast"].iter().any(|s| r.contains(s))
}

/// The settings row: "redraw at most N Hz", and why the automatic pace is what it is.
pub fn redraw_ui(ui: &mut Ui, redraw: &mut Redraw) {
    ui.label("redraw at most");
    let mut hz = redraw.hz();
    let response = ui
        .add(egui::DragValue::new(&mut hz).range(1.0..=120.0).speed(1.0).suffix(" Hz"))
        .on_hover_text("Most redraws a second for new data; a paused view redraws on input only");
    if response.changed() {
        redraw.chosen_hz = Some(hz);
    }
    match (&redraw.chosen_hz, &redraw.software) {
        (None, Some(name)) => {
            ui.small("(software renderer)").on_hover_text(format!(
                "{name} draws on the CPU: {SOFTWARE_HZ} Hz instead of {GPU_HZ} Hz keeps the window near half a core"
            ));
        }
        (Some(_), _) => {
            if ui.small_button("auto").on_hover_text("Back to the pace that suits the renderer").clicked() {
                redraw.chosen_hz = None;
            }
        }
        (None, None) => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn software_renderers_are_known_by_name() {
        assert!(is_software("llvmpipe (LLVM 15.0.6, 256 bits)"));
        assert!(is_software("Mesa lavapipe"));
        assert!(is_software("Google SwiftShader"));
        assert!(!is_software("NVIDIA GeForce RTX 3060/PCIe/SSE2"));
        assert!(!is_software("Mesa Intel(R) UHD Graphics 620 (KBL GT2)"));
    }

    #[test]
    fn the_users_choice_beats_the_renderers_pace() {
        let mut r = Redraw { chosen_hz: None, software: Some("llvmpipe".into()) };
        assert_eq!(r.hz(), SOFTWARE_HZ);
        r.software = None;
        assert_eq!(r.hz(), GPU_HZ);
        r.chosen_hz = Some(60.0);
        assert_eq!(r.hz(), 60.0);
    }
}
