// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "mesh_bridge.h"

#include <cstdlib>
#include <fstream>
#include <string>

#include <vcg/complex/algorithms/update/selection.h>

namespace mesh_bridge {

std::size_t availableMemoryBytes() {
    std::size_t available = 0;
    std::ifstream meminfo("/proc/meminfo");
    std::string key;
    std::size_t value_kb = 0;
    std::string unit;
    while (meminfo >> key >> value_kb >> unit)
        if (key == "MemAvailable:") {
            available = value_kb * 1024;
            break;
        }
    if (const char* limit = std::getenv("PCO_MEMORY_LIMIT_BYTES")) {
        const std::size_t cap = std::strtoull(limit, nullptr, 10);
        if (cap > 0 && (available == 0 || cap < available)) available = cap;
    }
    return available;
}

std::vector<double> vertexCoordinates(CMeshO& mesh) {
    vcg::tri::Allocator<CMeshO>::CompactEveryVector(mesh);
    std::vector<double> xyz(3 * mesh.vert.size());
    for (std::size_t i = 0; i < mesh.vert.size(); ++i)
        for (int c = 0; c < 3; ++c) xyz[3 * i + c] = static_cast<double>(mesh.vert[i].P()[c]);
    return xyz;
}

void writeVertexQuality(MeshModel& model, const std::vector<double>& values) {
    model.updateDataMask(MeshModel::MM_VERTQUALITY);
    for (std::size_t i = 0; i < values.size(); ++i) model.cm.vert[i].Q() = static_cast<Scalarm>(values[i]);
}

void writeVertexAttribute(CMeshO& mesh, const char* name, const std::vector<double>& values) {
    auto attribute = vcg::tri::Allocator<CMeshO>::GetPerVertexAttribute<Scalarm>(mesh, name);
    for (std::size_t i = 0; i < values.size(); ++i) attribute[i] = static_cast<Scalarm>(values[i]);
}

std::vector<double> readVertexAttribute(CMeshO& mesh, const char* name) {
    auto attribute = vcg::tri::Allocator<CMeshO>::FindPerVertexAttribute<Scalarm>(mesh, name);
    if (!vcg::tri::Allocator<CMeshO>::IsValidHandle(mesh, attribute)) return {};
    std::vector<double> values(mesh.vert.size());
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<double>(attribute[i]);
    return values;
}

std::vector<std::string> vertexAttributeNames(const CMeshO& mesh) {
    std::vector<std::string> names;
    for (const auto& attribute : mesh.vert_attr)
        if (!attribute._name.empty()) names.push_back(attribute._name);
    return names;
}

void deleteVertexAttribute(CMeshO& mesh, const std::string& name) {
    vcg::tri::Allocator<CMeshO>::DeletePerVertexAttribute(mesh, name);
}

int selectVertices(CMeshO& mesh, const std::vector<std::uint8_t>& mask) {
    int selected = 0;
    for (std::size_t i = 0; i < mask.size(); ++i) {
        if (mask[i]) {
            mesh.vert[i].SetS();
            ++selected;
        } else {
            mesh.vert[i].ClearS();
        }
    }
    return selected;
}

Deleted deleteSelectedVertices(MeshModel& model) {
    CMeshO& mesh = model.cm;
    const int vertices_before = mesh.vn;
    const int faces_before = mesh.fn;
    vcg::tri::UpdateSelection<CMeshO>::FaceClear(mesh);
    vcg::tri::UpdateSelection<CMeshO>::FaceFromVertexLoose(mesh);
    for (auto& face : mesh.face)
        if (!face.IsD() && face.IsS()) vcg::tri::Allocator<CMeshO>::DeleteFace(mesh, face);
    for (auto& vertex : mesh.vert)
        if (!vertex.IsD() && vertex.IsS()) vcg::tri::Allocator<CMeshO>::DeleteVertex(mesh, vertex);
    vcg::tri::Allocator<CMeshO>::CompactEveryVector(mesh);
    model.clearDataMask(MeshModel::MM_FACEFACETOPO);
    model.clearDataMask(MeshModel::MM_VERTFACETOPO);
    model.updateBoxAndNormals();
    return {vertices_before - mesh.vn, faces_before - mesh.fn};
}

void setVertexCoordinates(MeshModel& model, const std::vector<double>& xyz) {
    for (std::size_t i = 0; i < model.cm.vert.size(); ++i)
        model.cm.vert[i].P() = Point3m(static_cast<Scalarm>(xyz[3 * i]), static_cast<Scalarm>(xyz[3 * i + 1]),
                                       static_cast<Scalarm>(xyz[3 * i + 2]));
    model.updateBoxAndNormals();
}

}  // namespace mesh_bridge
