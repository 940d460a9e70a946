// What the automatic camera frames (Scene::framing, camera.frame_on): the part of the data the
// transfer function makes visible, or the near-body blocks, instead of the whole off-body
// domain, which in a CFD run is mostly far field (the demo's turbine filled a third of the
// frame's width). Computed once from the movie's first step, so that every frame and every piece
// of a movie rendered in pieces (--frames) shares one camera.
#pragma once

#include "core/math.h"
#include "kernels/step_view.h"
#include "render/renderer.h"
#include "render/scene.h"

namespace hv {

// The box holding what `settings`' transfer function shows of `step`: near-body vertices and
// AMR samples whose value has an extinction of at least 5% of the table's largest, trimmed to
// their 1st-99th percentiles per axis (a few stray visible samples do not widen the view) and
// padded by 5%. Empty when nothing is visible.
Box3f visible_box(const StepView& step, const RenderSettings& settings);

// The near-body blocks' vertices; empty when the step has none.
Box3f near_body_box(const StepView& step);

// The box `framing` asks for at `step`, falling back from visible to near-body to `domain`.
Box3f framing_box(Framing framing, const StepView& step, const RenderSettings& settings,
                  const Box3f& domain);

}  // namespace hv
