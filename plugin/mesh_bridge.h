// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
// Moves data between MeshLab's CMeshO and the core's plain arrays.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <common/ml_document/mesh_model.h>

namespace mesh_bridge {

/// Memory the filters may use: MemAvailable of /proc/meminfo, or PCO_MEMORY_LIMIT_BYTES if that is
/// set and smaller (to keep a shared machine's filters within bounds, and for tests). 0 if unknown.
std::size_t availableMemoryBytes();

/// Compacts the vertex vector and returns n×3 coordinates in double.
std::vector<double> vertexCoordinates(CMeshO& mesh);

void writeVertexQuality(MeshModel& model, const std::vector<double>& values);

/// Stores \p values as the per-vertex scalar attribute \p name (created if missing; pymeshlab reads
/// it with vertex_custom_scalar_attribute_array).
void writeVertexAttribute(CMeshO& mesh, const char* name, const std::vector<double>& values);

/// The per-vertex scalar attribute \p name of the (compact) mesh, or empty when it has none.
std::vector<double> readVertexAttribute(CMeshO& mesh, const char* name);

/// The names of the mesh's named per-vertex attributes (custom attributes), in the mesh's order.
std::vector<std::string> vertexAttributeNames(const CMeshO& mesh);

/// Deletes the per-vertex attribute \p name, freeing its storage (VCG's mesh destructor only empties
/// it: every attribute a mesh ever had otherwise stays allocated for the life of the process).
void deleteVertexAttribute(CMeshO& mesh, const std::string& name);

/// Selects exactly the vertices whose mask entry is 1; returns how many.
int selectVertices(CMeshO& mesh, const std::vector<std::uint8_t>& mask);

struct Deleted {
    int vertices = 0;
    int faces = 0;
};

/// Deletes the selected vertices and every face that uses one, then compacts the mesh.
Deleted deleteSelectedVertices(MeshModel& model);

/// Overwrites the coordinates of the (compact) vertex vector, then updates box and face normals.
void setVertexCoordinates(MeshModel& model, const std::vector<double>& xyz);

}  // namespace mesh_bridge
