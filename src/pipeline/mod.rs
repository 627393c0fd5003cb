//! The render driver: one path from a scene and options to a [`Frame`],
//! over any back end.
//!
//! Every render goes through [`render_on`]:
//! 1. validate the options and the scene;
//! 2. let the back end refuse what it cannot do at all ([`BackEnd::check`]:
//!    a size past its largest texture, a strategy it lacks, as
//!    `Err(Unsupported)`, see `strategy::Support`);
//! 3. refuse triangles f32 cannot place on screen (`vertex::clip`), on
//!    every back end, so that no triangle is dropped silently;
//! 4. let the back end get ready outside the frame's wall time
//!    ([`BackEnd::prepare`]: the GPU compiles the scene's shader variant);
//! 5. plan: `auto` becomes a concrete strategy ([`analysis::plan`], by the
//!    back end's [`BackEnd::cost`]);
//! 6. draw ([`BackEnd::draw`]);
//! 7. refuse what must be refused after drawing (`zbuffer` with
//!    translucent fragments in view), and build the frame with its timing.
//!
//! A back end implements only drawing and its cost model. The choice of
//! back end (`Backend::Auto`) happens in `crate::render`, before any of
//! this: a back end never falls back to another mid-frame.

pub mod analysis;

pub use crate::backend::{BackEnd, Drawn};
use crate::error::{Error, Result};
use crate::frame::{Frame, Timing};
use crate::options::RenderOptions;
use crate::scene::Scene;
use crate::strategy::{Strategy, Support};
use std::time::Instant;

/// Renders `scene` with `opts` on `backend` (`opts.backend` is not
/// consulted): the one driver every back end and study goes through.
pub fn render_on(backend: &dyn BackEnd, scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    opts.validate()?;
    scene.validate()?;
    let name = backend.kind().name();
    refuse_missing(backend, &opts.strategy, name)?;
    backend.check(scene, opts)?;
    crate::vertex::clip::check_scene_placeable(scene, opts.width, opts.height)?;
    let start = Instant::now();
    let (strategy, auto) = match opts.strategy {
        Strategy::Auto => {
            let choice = analysis::plan(scene, opts, backend)?;
            (choice.chosen, Some(choice))
        }
        s => (s, None),
    };
    if auto.is_some() {
        refuse_missing(backend, &strategy, name)?;
    }
    let opts = RenderOptions {
        strategy,
        ..opts.clone()
    };
    // Compilation is a one-time cost, kept out of the frame's wall time
    // (which holds auto's planning and the draw).
    let planned = start.elapsed();
    backend.prepare(scene, &strategy)?;
    let drawing = Instant::now();
    let drawn = backend.draw(scene, &opts)?;
    let wall = planned + drawing.elapsed();
    if strategy == Strategy::ZBuffer && drawn.stats.fragments > 0 {
        return Err(Error::option(
            "strategy",
            format!(
                "zbuffer cannot composite the {} translucent fragments in view: use abuffer, peel, a painter or auto",
                drawn.stats.fragments
            ),
        ));
    }
    Ok(Frame {
        width: opts.width,
        height: opts.height,
        pixels: drawn.pixels,
        timing: Timing {
            wall_ms: wall.as_secs_f64() * 1e3,
            gpu_ms: drawn.gpu_ms,
            stages: drawn.stages,
        },
        stats: drawn.stats,
        auto,
        emulated: match backend.support(&strategy) {
            Support::Emulated { how } => Some(how),
            _ => None,
        },
        overflow_map: drawn.overflow_map,
    })
}

impl crate::cpu::CpuRenderer {
    /// Renders `scene` with `opts` through the driver (the back end field
    /// is not consulted).
    pub fn render(&self, scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
        render_on(self, scene, opts)
    }
}

#[cfg(feature = "gpu")]
impl crate::gpu::GpuRenderer {
    /// Renders `scene` with `opts` through the driver (the back end field
    /// is not consulted).
    pub fn render(&self, scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
        render_on(self, scene, opts)
    }
}

fn refuse_missing(backend: &dyn BackEnd, strategy: &Strategy, name: &'static str) -> Result<()> {
    match backend.support(strategy) {
        Support::Missing { why } => Err(Error::Unsupported {
            backend: name,
            what: format!("the {strategy} strategy ({why})"),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::pass_cost;
    use crate::frame::RenderStats;
    use crate::options::Backend;
    use crate::scene::presets;
    use crate::strategy::Demand;
    use std::cell::RefCell;

    /// A back end that draws nothing and records what it was asked.
    struct Probe {
        missing: Option<Strategy>,
        fragments: u64,
        drawn: RefCell<Vec<Strategy>>,
    }

    impl BackEnd for Probe {
        fn kind(&self) -> Backend {
            Backend::Cpu
        }
        fn support(&self, s: &Strategy) -> Support {
            if Some(*s) == self.missing {
                Support::Missing {
                    why: "not in this probe",
                }
            } else {
                Support::Native
            }
        }
        fn cost(&self, s: &Strategy, d: &Demand) -> f64 {
            // The plain pass-count model (the A-buffer as 3 passes).
            pass_cost(s, d, 2)
        }
        fn draw(&self, _: &Scene, opts: &RenderOptions) -> Result<Drawn> {
            self.drawn.borrow_mut().push(opts.strategy);
            Ok(Drawn {
                pixels: vec![[0.0; 4]; (opts.width * opts.height) as usize],
                stats: RenderStats {
                    fragments: self.fragments,
                    ..Default::default()
                },
                gpu_ms: None,
                overflow_map: None,
                stages: None,
            })
        }
    }

    fn probe(missing: Option<Strategy>, fragments: u64) -> Probe {
        Probe {
            missing,
            fragments,
            drawn: RefCell::new(Vec::new()),
        }
    }

    fn opts(strategy: Strategy) -> RenderOptions {
        RenderOptions {
            strategy,
            width: 32,
            height: 32,
            ..Default::default()
        }
    }

    #[test]
    fn a_missing_strategy_is_unsupported_and_never_drawn() {
        let scene = presets::build("stack").unwrap();
        let p = probe(Some(Strategy::ABuffer), 1);
        let e = render_on(&p, &scene, &opts(Strategy::ABuffer)).unwrap_err();
        assert!(matches!(e, Error::Unsupported { .. }), "{e}");
        assert!(e.to_string().contains("abuffer"), "{e}");
        assert!(p.drawn.borrow().is_empty());
    }

    #[test]
    fn auto_is_planned_before_drawing_and_the_frame_says_why() {
        // The stack's quads face the camera at distinct depths: a painter's
        // order is exact, so auto draws painter-object.
        let scene = presets::build("stack").unwrap();
        let p = probe(None, 1);
        let f = render_on(&p, &scene, &opts(Strategy::Auto)).unwrap();
        assert_eq!(*p.drawn.borrow(), [Strategy::PainterObject]);
        assert_eq!(f.auto.unwrap().chosen, Strategy::PainterObject);
    }

    #[test]
    fn auto_skips_what_the_back_end_lacks() {
        let scene = presets::build("stack").unwrap();
        let p = probe(Some(Strategy::PainterObject), 1);
        render_on(&p, &scene, &opts(Strategy::Auto)).unwrap();
        assert_eq!(*p.drawn.borrow(), [Strategy::PainterTriangle]);
    }

    #[test]
    fn an_emulated_strategy_is_drawn_and_marked() {
        struct Emulating(Probe);
        impl BackEnd for Emulating {
            fn kind(&self) -> Backend {
                Backend::Gpu
            }
            fn support(&self, _: &Strategy) -> Support {
                Support::Emulated { how: "replayed" }
            }
            fn cost(&self, s: &Strategy, d: &Demand) -> f64 {
                self.0.cost(s, d)
            }
            fn draw(&self, scene: &Scene, opts: &RenderOptions) -> Result<Drawn> {
                self.0.draw(scene, opts)
            }
        }
        let scene = presets::build("stack").unwrap();
        let f = render_on(&Emulating(probe(None, 1)), &scene, &opts(Strategy::ABuffer)).unwrap();
        assert_eq!(f.emulated, Some("replayed"));
        let f = render_on(&probe(None, 1), &scene, &opts(Strategy::ABuffer)).unwrap();
        assert_eq!(f.emulated, None);
    }

    #[test]
    fn zbuffer_with_translucent_fragments_is_refused_with_their_count() {
        let scene = presets::build("stack").unwrap();
        let e = render_on(&probe(None, 17), &scene, &opts(Strategy::ZBuffer)).unwrap_err();
        assert!(e.to_string().contains("17 translucent fragments"), "{e}");
        assert!(render_on(&probe(None, 0), &scene, &opts(Strategy::ZBuffer)).is_ok());
    }

    #[test]
    fn bad_options_are_refused_before_the_back_end_is_asked() {
        let scene = presets::build("stack").unwrap();
        let p = probe(None, 0);
        let o = RenderOptions {
            width: 0,
            ..opts(Strategy::ABuffer)
        };
        assert!(render_on(&p, &scene, &o).is_err());
        assert!(p.drawn.borrow().is_empty());
    }
}
