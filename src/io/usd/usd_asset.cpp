// Asset meshes through Sdf (see usd_asset.h).
#include "io/usd/usd_asset.h"

#include "core/math/xform.h"
#include "io/usd/usd_runtime.h"

#include <pxr/sdf/attributeSpec.h>
#include <pxr/sdf/layer.h>
#include <pxr/sdf/path.h>
#include <pxr/sdf/primSpec.h>
#include <pxr/sdf/relationshipSpec.h>
#include <pxr/vt/array.h>
#include <pxr/vt/value.h>

#include <glm/mat3x3.hpp>

#include <stdexcept>
#include <vector>

namespace celwater::io {

using namespace pxr;

namespace {

struct Affine {
    glm::dmat3 m{1.0};
    glm::dvec3 t{0.0};
    glm::dvec3 apply(const glm::dvec3& p) const { return m * p + t; }
    Affine then(const Affine& inner) const { return {m * inner.m, m * inner.t + t}; }
};

template <class T>
bool defaultOf(const SdfPrimSpecHandle& prim, const char* name, T& out) {
    SdfAttributeSpecHandle a = prim->GetAttributes().get(TfToken(name));
    if (!a || !a->HasDefaultValue()) return false;
    const VtValue v = a->GetDefaultValue();
    if (!v.IsHolding<T>()) return false;
    out = v.UncheckedGet<T>();
    return true;
}

/// The prim's own ops, in xformOpOrder (outermost first).
Affine localXform(const SdfPrimSpecHandle& prim) {
    Affine x;
    VtTokenArray order;
    if (!defaultOf(prim, "xformOpOrder", order)) return x;
    for (const TfToken& op : order) {
        Affine step;
        if (op == "xformOp:translate") {
            GfVec3d t(0.0);
            GfVec3f tf(0.0f);
            if (defaultOf(prim, "xformOp:translate", t)) step.t = glm::dvec3(t[0], t[1], t[2]);
            else if (defaultOf(prim, "xformOp:translate", tf)) step.t = glm::dvec3(tf[0], tf[1], tf[2]);
        } else if (op == "xformOp:rotateXYZ") {
            GfVec3f r(0.0f);
            if (defaultOf(prim, "xformOp:rotateXYZ", r)) step.m = rotationXYZ({r[0], r[1], r[2]});
        } else if (op == "xformOp:scale") {
            GfVec3f s(1.0f);
            if (defaultOf(prim, "xformOp:scale", s))
                step.m = glm::dmat3(glm::dvec3(s[0], 0, 0), glm::dvec3(0, s[1], 0),
                                    glm::dvec3(0, 0, s[2]));
        } else {
            throw std::runtime_error("unsupported transform op " + op.GetString() + " on " +
                                     prim->GetPath().GetString());
        }
        x = x.then(step);
    }
    return x;
}

/// The mesh's flat colour (see readAssetGeometry).
glm::dvec3 meshColor(const SdfPrimSpecHandle& mesh) {
    VtVec3fArray display;
    if (defaultOf(mesh, "primvars:displayColor", display) && !display.empty())
        return {display[0][0], display[0][1], display[0][2]};
    SdfRelationshipSpecHandle binding = mesh->GetRelationships().get(TfToken("material:binding"));
    if (binding) {
        for (const SdfPath& target : binding->GetTargetPathList().GetAddedOrExplicitItems()) {
            SdfPrimSpecHandle material = mesh->GetLayer()->GetPrimAtPath(target);
            if (!material) continue;
            for (const SdfPrimSpecHandle& shader : material->GetNameChildren()) {
                GfVec3f c;
                if (shader->GetTypeName() == "Shader" && defaultOf(shader, "inputs:diffuseColor", c))
                    return {c[0], c[1], c[2]};
            }
        }
    }
    return glm::dvec3(0.18);
}

void collect(const SdfPrimSpecHandle& prim, const Affine& parent, AssetGeometry& out) {
    const Affine here = parent.then(localXform(prim));
    if (prim->GetTypeName() == "Mesh") {
        VtVec3fArray points;
        VtIntArray counts, indices;
        if (defaultOf(prim, "points", points) && defaultOf(prim, "faceVertexCounts", counts) &&
            defaultOf(prim, "faceVertexIndices", indices)) {
            PolyMesh& mesh = out.mesh;
            const int base = static_cast<int>(mesh.points.size());
            for (const GfVec3f& p : points) mesh.points.push_back(here.apply({p[0], p[1], p[2]}));
            mesh.faceCounts.insert(mesh.faceCounts.end(), counts.begin(), counts.end());
            for (int i : indices) mesh.faceIndices.push_back(i + base);
            out.faceColors.insert(out.faceColors.end(), counts.size(), meshColor(prim));
        }
    }
    for (const SdfPrimSpecHandle& child : prim->GetNameChildren()) collect(child, here, out);
}

}  // namespace

AssetGeometry readAssetGeometry(const std::string& path) {
    initUsdRuntime();
    SdfLayerRefPtr layer = SdfLayer::FindOrOpen(path);
    if (!layer) throw std::runtime_error(path + ": cannot open as a USD layer");
    const TfToken root = layer->GetDefaultPrim();
    if (root.IsEmpty()) throw std::runtime_error(path + ": the layer has no defaultPrim");
    SdfPrimSpecHandle prim = layer->GetPrimAtPath(SdfPath::AbsoluteRootPath().AppendChild(root));
    if (!prim) throw std::runtime_error(path + ": the defaultPrim " + root.GetString() + " is not defined");
    AssetGeometry out;
    collect(prim, Affine{}, out);
    if (out.mesh.points.empty()) throw std::runtime_error(path + ": no Mesh with points below " + root.GetString());
    return out;
}

PolyMesh readAssetMeshes(const std::string& path) { return readAssetGeometry(path).mesh; }

}  // namespace celwater::io
