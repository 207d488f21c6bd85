//! The fitter: the differentiable surface to move (PHRIT or LBS), the LBS template for the
//! hypotheses, and the shape prior γ̄.

use crate::fit::error::FitError;
use crate::fit::shared::surface::DiffSurface;
use crate::skeleton::Skeleton;

/// What is fitted: a differentiable surface over the template's rest skeleton, the LBS
/// template for choosing hypotheses, and the prior shape code γ̄.
pub struct Fitter {
    pub(in crate::fit) rest: Skeleton,
    pub(in crate::fit) surface: DiffSurface,
    /// The same model on a coarser canonical mesh, for the fit's first steps.
    pub(in crate::fit) coarse: Option<DiffSurface>,
    pub(in crate::fit) lbs: DiffSurface,
    pub(in crate::fit) mean_gamma: Vec<f32>,
}

impl Fitter {
    /// A fitter moving `surface` over the template rest skeleton `rest`, with `lbs` (the
    /// template under LBS) for hypotheses and `mean_gamma` as the shape prior.
    pub fn new(
        rest: &Skeleton,
        surface: DiffSurface,
        lbs: DiffSurface,
        mean_gamma: Vec<f32>,
    ) -> Fitter {
        Fitter {
            rest: rest.clone(),
            surface,
            coarse: None,
            lbs,
            mean_gamma,
        }
    }

    /// The LBS baseline: the template moved by linear blend skinning (no shape code).
    pub fn lbs(template: &crate::Template) -> Fitter {
        let canonical = crate::model::infer::Canonical::template(template);
        let surface = DiffSurface::lbs(&canonical, &template.rest);
        let lbs = DiffSurface::lbs(&canonical, &template.rest);
        Fitter::new(&template.rest, surface, lbs, Vec::new())
    }

    /// PHRIT: `model`'s canonical mesh at `resolution` (cached) moved by the DeformNets with
    /// their hand-written reverse pass (the first 60 % of the steps on a coarser mesh,
    /// [`coarse_resolution`]); the mean training code is the shape prior.
    pub fn phrit(
        model: &crate::engine::LoadedModel,
        template: &crate::Template,
        resolution: usize,
    ) -> Result<Fitter, FitError> {
        let surface = phrit_surface(model, template, resolution)?;
        let lbs = DiffSurface::lbs(
            &crate::model::infer::Canonical::template(template),
            &template.rest,
        );
        let mut f = Fitter::new(&template.rest, surface, lbs, model.gamma(None)?);
        let coarse = coarse_resolution(resolution);
        if coarse < resolution {
            f.coarse = Some(phrit_surface(model, template, coarse)?);
        }
        Ok(f)
    }

    /// Whether the surface has a shape code.
    pub fn has_shape_code(&self) -> bool {
        self.surface.has_shape_code()
    }
}

/// The canonical-mesh resolution of a PHRIT fit's first, coarse steps for a fit at
/// `resolution`: three quarters of it (48 for the default 64), none below 32.
pub fn coarse_resolution(resolution: usize) -> usize {
    (resolution * 3 / 4).max(32).min(resolution)
}

/// `model`'s canonical mesh at `resolution` (cached) as a differentiable surface through the
/// hand-written reverse pass on the engine's weights ([`DiffSurface::phrit_fast`]).
pub(in crate::fit) fn phrit_surface(
    model: &crate::engine::LoadedModel,
    template: &crate::Template,
    resolution: usize,
) -> Result<DiffSurface, FitError> {
    let canonical = model.canonical(template, resolution)?;
    Ok(DiffSurface::phrit_fast(
        &model.weights,
        &canonical,
        &template.rest,
    ))
}
