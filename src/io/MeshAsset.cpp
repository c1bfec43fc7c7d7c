// SPDX-License-Identifier: Apache-2.0
/// @file MeshAsset.cpp
/// @brief Mesh shapes: OBJ and PLY read with Assimp, turned into level sets with OpenVDB's
/// mesh-to-volume (see Assets.h).
#include <spindrift/Assets.h>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>

#include <filesystem>
#include <map>
#include <unordered_map>

namespace spindrift {

using namespace openvdb;

MeshData readMesh(const ShapeSpec& shape)
{
    const std::string where = shape.jsonPath + ".file";
    std::error_code ec;
    if (!std::filesystem::is_regular_file(shape.file, ec))
        throw InputError(where + ": no such file " + shape.file);
    Assimp::Importer importer;
    // Pre-transformed vertices put every node's mesh in the file's world frame.
    const aiScene* scene = importer.ReadFile(
        shape.file, aiProcess_Triangulate | aiProcess_PreTransformVertices |
                        aiProcess_JoinIdenticalVertices);
    if (!scene || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE))
        throw InputError(where + ": cannot read mesh " + shape.file + " (" +
                         importer.GetErrorString() + ")");

    // Weld by exact position across the file's meshes, so a closed object split into parts
    // (by material, say) still reads as closed.
    MeshData mesh;
    std::map<std::array<float, 3>, Index32> welded;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
        const aiMesh* am = scene->mMeshes[m];
        std::vector<Index32> index(am->mNumVertices);
        for (unsigned v = 0; v < am->mNumVertices; ++v) {
            const aiVector3D& p = am->mVertices[v];
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                throw InputError(where + ": mesh " + shape.file + " has a non-finite vertex");
            const auto [it, added] =
                welded.emplace(std::array<float, 3>{p.x, p.y, p.z}, Index32(mesh.points.size()));
            if (added) mesh.points.emplace_back(p.x, p.y, p.z);
            index[v] = it->second;
        }
        for (unsigned f = 0; f < am->mNumFaces; ++f) {
            const aiFace& face = am->mFaces[f];
            if (face.mNumIndices != 3) continue; // points and lines
            const Vec3I t(index[face.mIndices[0]], index[face.mIndices[1]], index[face.mIndices[2]]);
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue; // degenerate
            mesh.triangles.push_back(t);
        }
    }
    if (mesh.triangles.empty())
        throw InputError(where + ": mesh " + shape.file + " holds no triangles");

    std::unordered_map<uint64_t, int> edges;
    edges.reserve(mesh.triangles.size() * 3);
    for (const Vec3I& t : mesh.triangles)
        for (int e = 0; e < 3; ++e) {
            const uint64_t a = t[e], b = t[(e + 1) % 3];
            ++edges[std::min(a, b) << 32 | std::max(a, b)];
        }
    mesh.closed = true;
    for (const auto& [edge, uses] : edges)
        if (uses != 2) {
            mesh.closed = false;
            break;
        }
    return mesh;
}

AssetInfo inspectMesh(const ShapeSpec& shape, double* area)
{
    const MeshData mesh = readMesh(shape);
    AssetInfo info;
    info.gridClass = mesh.closed ? "closed mesh" : "open mesh";
    for (const Vec3s& p : mesh.points) info.worldBounds.expand(Vec3d(p));
    if (area) {
        *area = 0;
        for (const Vec3I& t : mesh.triangles) {
            const Vec3d a(mesh.points[t[0]]), b(mesh.points[t[1]]), c(mesh.points[t[2]]);
            *area += 0.5 * (b - a).cross(c - a).length();
        }
    }
    if (!mesh.closed && shape.openMesh == ShapeSpec::OpenMesh::Refuse)
        throw InputError(shape.jsonPath + ".file: mesh " + shape.file +
                         " is not closed (an edge is not shared by exactly two triangles) and "
                         "\"open\" is \"refuse\"; close it or use \"open\": \"shell\"");
    return info;
}

FloatGrid::Ptr loadMeshLevelSet(const ShapeSpec& shape, const math::Transform& xform,
                                float halfWidth)
{
    const MeshData mesh = readMesh(shape);
    const double dx = xform.voxelSize()[0];
    if (mesh.closed)
        return tools::meshToLevelSet<FloatGrid>(xform, mesh.points, mesh.triangles, halfWidth);
    if (shape.openMesh == ShapeSpec::OpenMesh::Refuse)
        throw InputError(shape.jsonPath + ".file: mesh " + shape.file +
                         " is not closed (an edge is not shared by exactly two triangles) and "
                         "\"open\" is \"refuse\"; close it or use \"open\": \"shell\"");
    // An open surface has no inside: make it a shell phi = d - h of half thickness h around it.
    const double h = 0.5 * (shape.thickness > 0 ? shape.thickness : 2 * dx);
    const float band = float(halfWidth * dx);
    FloatGrid::Ptr udf = tools::meshToUnsignedDistanceField<FloatGrid>(
        xform, mesh.points, mesh.triangles, std::vector<Vec4I>(), float(halfWidth + h / dx + 1));
    FloatGrid::Ptr out = FloatGrid::create(band);
    out->setTransform(xform.copy());
    out->setGridClass(GRID_LEVEL_SET);
    out->tree().topologyUnion(udf->tree());
    tree::LeafManager<FloatTree> leaves(out->tree());
    leaves.foreach([&](FloatTree::LeafNodeType& leaf, size_t) {
        tree::ValueAccessor<const FloatTree> d(udf->tree());
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const float v = float(d.getValue(it.getCoord()) - h);
            if (std::abs(v) < band) it.setValue(v);
            else leaf.setValueOff(it.pos(), v < 0 ? -band : band);
        }
    });
    tools::pruneLevelSet(out->tree());
    tools::signedFloodFill(out->tree());
    return out;
}

} // namespace spindrift
