//! What the desktop window (`meshlight-window`) and the browser
//! (`meshlight-web`) share, so that both show one viewer: the egui side
//! panel, help and messages ([`panel`], shown for a viewer by [`show`]),
//! and the viewer's 3-D view drawn
//! with wgpu into any colour target ([`ViewGpu`]). No window system here:
//! each front end brings its own device, surface and events.
//!
//! ```no_run
//! # fn frame(view: &mut meshlight_ui::ViewGpu, viewer: &meshlight_viewer::Viewer,
//! #          target: &meshlight_gpu::wgpu::TextureView) -> anyhow::Result<()> {
//! let mut encoder = view.device().create_command_encoder(&Default::default());
//! view.encode(&mut encoder, target, (640, 480), viewer, &[])?;
//! view.queue().submit([encoder.finish()]);
//! # Ok(()) }
//! ```

mod frame;
pub mod panel;
mod view;

pub use frame::{FrameInfo, show};
pub use view::{ViewGpu, undrawable};
