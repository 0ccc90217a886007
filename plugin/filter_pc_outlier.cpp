// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#include "filter_pc_outlier.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>

#include <pco/density_outliers.h>
#include <pco/plane_projection.h>
#include <pco/two_stage.h>

#include "mesh_bridge.h"

namespace {

const char* const kCitation =
    "<br><br>After <i>Ning X., Li F., Tian G., Wang Y.</i>, <b>An efficient outlier removal method for "
    "scattered point cloud data</b>, PLOS ONE 13(8): e0201280, 2018.";

QStringList densityScaleNames() {
    QStringList names;
    for (int scale = 0; scale < pco::kDensityScaleCount; ++scale)
        names << pco::densityScaleName(static_cast<pco::DensityScale>(scale));
    return names;
}

pco::ProgressFn progressFor(vcg::CallBackPos* cb, const char* text) {
    if (!cb) return {};
    return [cb, text](int percent) { return cb(percent, text); };
}

pco::DensityParams densityParams(const RichParameterList& parameters) {
    pco::DensityParams params;
    params.k_neighbors = parameters.getInt("k_neighbors");
    const int scale = parameters.getEnum("density_scale");
    if (scale < 0 || scale >= densityScaleNames().size())
        throw MLException(QString("density_scale must be in [0, %1], got %2").arg(densityScaleNames().size() - 1).arg(scale));
    params.density_scale = static_cast<pco::DensityScale>(scale);
    params.min_component_size = parameters.getInt("min_component_size");
    params.use_viewpoint = parameters.getBool("use_viewpoint");
    const Point3m viewpoint = parameters.getPoint3m("viewpoint");
    for (int c = 0; c < 3; ++c) params.viewpoint[c] = static_cast<double>(viewpoint[c]);
    params.estimate_viewpoint = parameters.getBool("estimate_viewpoint");
    return params;
}

/// Stage 2's guards, the same parameters in the projection and two-stage filters.
void readPlaneGuards(const RichParameterList& parameters, pco::PlaneParams& params) {
    params.max_surface_variation = parameters.getFloat("max_surface_variation");
    params.noise_guard_factor = parameters.getFloat("noise_guard_factor");
    params.plane_guard_factor = parameters.getFloat("plane_guard_factor");
    params.plane_scales = parameters.getInt("plane_scales");
    params.min_deviation_sigmas = parameters.getFloat("min_deviation_sigmas");
    params.fit_quadrics = parameters.getBool("fit_quadrics");
    params.thin_parts = parameters.getBool("thin_parts");
    params.neighbour_surfaces = parameters.getBool("neighbour_surfaces");
}

/// The per-vertex attribute that keeps why stage 1 removed a vertex (pco::OutlierReason, 0 kept), and its legend.
const char* const kReasonAttribute = "outlier_reason";
#define PCO_REASON_LEGEND "1 sparse, 2 small group, 3 veil, 4 among strays"

/// A per-vertex attribute pymeshlab_ext's tiled runner adds to a tile loaded with a halo of its neighbours'
/// points: each vertex's distance to the edge of what was loaded (pco::PointsView::margin). The stage-1 and
/// projection filters then write kExactAttribute (1 where the vertex's result is the whole cloud's), and the
/// projection filter kVariationAttribute and kPlaneVariationAttribute, the surface and plane variations its guard
/// compares; stage 1 also writes
/// kReachAttribute, how far each vertex's own searches looked (so that a halo too narrow can be widened enough).
const char* const kMarginAttribute = "tile_margin";
/// For the halo's vertices, what they are for (pco::WindowRole: 1 scored, 2 neighbour only); 0 for the tile's own.
const char* const kHaloAttribute = "tile_halo";
const char* const kExactAttribute = "tile_exact";
const char* const kReachAttribute = "tile_reach";
/// The two-stage filter's, see pco::TwoStageResult: its stage 2 is exact for a vertex where kPlaneExactAttribute is 1,
/// and its second look's target where kSheetExactAttribute is.
const char* const kPlaneExactAttribute = "tile_plane_exact";
const char* const kSheetExactAttribute = "tile_sheet_exact";
const char* const kVariationAttribute = "plane_variation";
const char* const kPlaneVariationAttribute = "plane_guard_variation";  ///< pco::Projection::plane_variation
/// With a second look at thin parts, where each vertex goes when its plane fails the whole cloud's guard, one
/// attribute a coordinate (pco::Projection::sheet_xyz).
const char* const kSheetAttributes[3] = {"thin_part_x", "thin_part_y", "thin_part_z"};

std::vector<double> asDoubles(const std::vector<std::uint8_t>& flags) { return {flags.begin(), flags.end()}; }

/// The window a tiled run loaded (kMarginAttribute, kHaloAttribute), as the view of \p xyz the core reads.
struct Window {
    std::vector<double> margin;
    std::vector<std::uint8_t> role;

    explicit Window(CMeshO& mesh) : margin(mesh_bridge::readVertexAttribute(mesh, kMarginAttribute)) {
        for (double halo : mesh_bridge::readVertexAttribute(mesh, kHaloAttribute))
            role.push_back(halo >= 2.0 ? pco::kNeighbourPoint : halo >= 1.0 ? pco::kScoredPoint : pco::kOwnPoint);
    }
    pco::PointsView view(const std::vector<double>& xyz) const {
        return {xyz.data(), xyz.size() / 3, margin.empty() ? nullptr : margin.data(),
                role.size() == margin.size() && !margin.empty() ? role.data() : nullptr};
    }
};

/// Stage 1's removals per reason, for the log and the filters' results.
struct Stage1Summary {
    int sparse = 0;
    int small_group = 0;
    int veil = 0;
    int among_strays = 0;
    int detached = 0;  ///< detached points, whatever their reason
    int structure = 0;  ///< kept on a line or in a volume, which the density or the veil test alone would remove
    double threshold = 0.0;
    bool automatic = false;
    double angular_step = 0.0;  ///< radians, with a viewpoint
    int largest_group = 0;      ///< points in the largest component of the neighbour graph
    pco::ViewpointEstimate estimate;  ///< not found where not asked for or a viewpoint was given

    Stage1Summary(const std::vector<pco::OutlierReason>& reasons, const pco::DensityResult& density,
                  double applied_threshold, double requested_threshold)
        : threshold(applied_threshold), automatic(requested_threshold == 0.0), angular_step(density.angular_step),
          largest_group(static_cast<int>(density.largest_component)), estimate(density.viewpoint_estimate) {
        for (pco::OutlierReason reason : reasons) {
            sparse += reason == pco::OutlierReason::Sparse;
            small_group += reason == pco::OutlierReason::SmallGroup;
            veil += reason == pco::OutlierReason::Veil;
            among_strays += reason == pco::OutlierReason::AmongStrays;
        }
        for (std::uint8_t flag : density.detached) detached += flag;
        for (std::uint8_t flag : density.structure) structure += flag;
    }

    QString text() const {
        QString out = QString("%1 sparse (pro >= %2%3), ").arg(sparse).arg(threshold, 0, 'f', 4).arg(automatic ? " automatic" : "");
        if (angular_step > 0.0)
            out += QString("%1 veil (%2viewpoint, angular step %3 deg), ")
                       .arg(veil).arg(estimate.found ? "estimated " : "").arg(angular_step * 180.0 / M_PI, 0, 'f', 3);
        out += QString("%1 among strays, %2 in small detached groups").arg(among_strays).arg(small_group);
        return structure ? out + QString("; %1 kept on lines or in volumes (wires, canopies)").arg(structure) : out;
    }

    /// One line on the station estimate, or empty where none was attempted.
    QString estimateText() const {
        if (estimate.found)
            return QString("Scanner position estimated at (%1, %2, %3): nearest gaps follow range within %4 %")
                .arg(estimate.position[0], 0, 'g', 6).arg(estimate.position[1], 0, 'g', 6)
                .arg(estimate.position[2], 0, 'g', 6).arg(100.0 * estimate.spread, 0, 'f', 1);
        if (std::isfinite(estimate.spread))
            return QString("No single scanner position explains the sampling (gaps off range by %1 %, ranges x%2): "
                           "no veil test").arg(100.0 * estimate.spread, 0, 'f', 1).arg(estimate.range_ratio, 0, 'f', 1);
        return {};
    }

    void addTo(std::map<std::string, QVariant>& results) const {
        results["sparse_number"] = sparse;
        results["small_group_number"] = small_group;
        results["veil_number"] = veil;
        results["among_strays_number"] = among_strays;
        results["detached_number"] = detached;
        results["structure_number"] = structure;
        results["prob_threshold"] = threshold;
        results["angular_step"] = angular_step;
        results["largest_group_number"] = largest_group;
        results["viewpoint_estimated"] = estimate.found;
        results["estimated_viewpoint"] = QVariant::fromValue(
            Point3m(Scalarm(estimate.position[0]), Scalarm(estimate.position[1]), Scalarm(estimate.position[2])));
    }
};

void writeReasons(CMeshO& mesh, const std::vector<pco::OutlierReason>& reasons) {
    std::vector<double> codes(reasons.size());
    for (std::size_t i = 0; i < reasons.size(); ++i) codes[i] = static_cast<double>(reasons[i]);
    mesh_bridge::writeVertexAttribute(mesh, kReasonAttribute, codes);
}

/// All n points, the kept ones (mask 0) at their rows of \p kept_xyz, the others where they were.
std::vector<double> keptMovedInPlace(std::vector<double> xyz, const std::vector<std::uint8_t>& outliers,
                                     const std::vector<double>& kept_xyz) {
    std::size_t row = 0;
    for (std::size_t i = 0; i < outliers.size(); ++i) {
        if (outliers[i]) continue;
        std::copy(&kept_xyz[3 * row], &kept_xyz[3 * row] + 3, &xyz[3 * i]);
        ++row;
    }
    return xyz;
}

/// Writes \p xyz (n × 3, by vertex) as the kSheetAttributes; nothing when empty.
void writeSheetTargets(CMeshO& mesh, const std::vector<double>& xyz) {
    for (int c = 0; c < 3 && !xyz.empty(); ++c) {
        std::vector<double> coordinate(xyz.size() / 3);
        for (std::size_t i = 0; i < coordinate.size(); ++i) coordinate[i] = xyz[3 * i + c];
        mesh_bridge::writeVertexAttribute(mesh, kSheetAttributes[c], coordinate);
    }
}

/// Runs \p body, turning any core error into the MLException that MeshLab's GUI and pymeshlab report.
template <class Body>
auto guarded(const QString& filter, Body body) -> decltype(body()) {
    try {
        return body();
    } catch (const MLException&) {
        throw;
    } catch (const pco::Cancelled&) {
        throw MLException(filter + ": cancelled");
    } catch (const std::bad_alloc&) {
        throw MLException(filter + ": not enough memory for this cloud");
    } catch (const std::exception& e) {
        throw MLException(filter + ": " + e.what());
    }
}

void requireVertices(const MeshModel& model, int at_least, const QString& why) {
    if (model.cm.vn < at_least)
        throw MLException(QString("The mesh has %1 %2; %3")
                              .arg(model.cm.vn)
                              .arg(model.cm.vn == 1 ? "vertex" : "vertices")
                              .arg(why));
}

/// Refuses a mesh whose coordinates (copied out of it) and \p core_bytes of the core's working memory
/// would not fit in the memory available, rather than let the OOM killer end MeshLab.
void requireMemory(const QString& filter, const MeshModel& model, std::size_t core_bytes) {
    const std::size_t n = static_cast<std::size_t>(model.cm.vn);
    const std::size_t needed = 3 * sizeof(double) * n + core_bytes;
    const std::size_t available = mesh_bridge::availableMemoryBytes();
    if (available > 0 && needed > available)
        throw MLException(QString("%1: %2 vertices need about %3 MB of memory, but only %4 MB are available")
                              .arg(filter).arg(n).arg(needed >> 20).arg(available >> 20));
}

double secondsSince(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

FilterPcOutlierPlugin::FilterPcOutlierPlugin() {
    typeList = {FP_PC_DENSITY_SELECT, FP_PC_PLANE_PROJECT, FP_PC_TWO_STAGE, FP_REMOVE_VERTEX_ATTRIBUTES};
    for (ActionIDType id : types()) actionList.push_back(new QAction(filterName(id), this));
}

QString FilterPcOutlierPlugin::pluginName() const { return "FilterPcOutlier"; }

QString FilterPcOutlierPlugin::filterName(ActionIDType filter) const {
    switch (filter) {
    case FP_PC_DENSITY_SELECT: return "Select Outliers by Local Density";
    case FP_PC_PLANE_PROJECT: return "Project Points onto Local Fitting Planes";
    case FP_PC_TWO_STAGE: return "Remove Outliers: Density then Plane Projection";
    case FP_REMOVE_VERTEX_ATTRIBUTES: return "Remove Custom Vertex Attributes";
    default: assert(0); return QString();
    }
}

QString FilterPcOutlierPlugin::pythonFilterName(ActionIDType filter) const {
    switch (filter) {
    case FP_PC_DENSITY_SELECT: return "compute_selection_point_cloud_outliers_by_density";
    case FP_PC_PLANE_PROJECT: return "apply_coord_point_cloud_plane_projection";
    case FP_PC_TWO_STAGE: return "meshing_remove_point_cloud_outliers_two_stage";
    case FP_REMOVE_VERTEX_ATTRIBUTES: return "meshing_remove_custom_vertex_attributes";
    default: assert(0); return QString();
    }
}

QString FilterPcOutlierPlugin::filterInfo(ActionIDType filter) const {
    switch (filter) {
    case FP_PC_DENSITY_SELECT:
        return QString(
                   "Selects the vertices that lie in a sparse region compared with their neighbours: sparse "
                   "outliers and detached clusters. For each vertex p with k nearest neighbours q, "
                   "LD(p) = 1/k &Sigma; exp(&minus;|p&minus;q| / d&#772;) and the outlier probability is "
                   "pro(p) = 1 &minus; LD(p); vertices with pro &ge; &delta; are selected. pro is stored as "
                   "vertex quality (1 for vertices selected for another reason), so <i>Colorize by vertex "
                   "quality</i> and the quality histogram show it. "
                   "Small blobs detached from the rest (see <i>Smallest kept group</i>) and, with the scanner "
                   "position (given, or estimated from a single-station scan's sampling: the log says which), "
                   "veil points (mixed pixels, dust) are selected too. Vertices on a line (a wire hit on some "
                   "rows only) and vertices inside a volume of kept points (a canopy's leaves) stay, whatever "
                   "their pro, and so, with the scanner position, do vertices on the volume's near side with "
                   "nothing before them on the adjacent rays (a canopy's front leaves; the log counts them all). A vertex dense enough but with sparse outliers (or vertices "
                   "already found among strays, in a second round) for 30 % of its neighbours, off any line or "
                   "surface, is selected as lying among strays. Why each vertex is "
                   "selected is kept in the per-vertex attribute <i>outlier_reason</i> (" PCO_REASON_LEGEND "). "
                   "To look before deleting: the red selection hides the colours, so use <i>Select None</i> "
                   "and <i>Colorize by vertex quality</i> with a percentile-clamped range. "
                   "Delete the selection with <i>Delete Selected Vertices</i>.") +
               kCitation;
    case FP_PC_PLANE_PROJECT:
        return QString(
                   "Moves vertices attached to the surface but off it (non-isolated outliers) back onto it: the "
                   "least-squares plane (PCA) of each vertex's k nearest neighbours, and by default a quadric "
                   "over that plane, which follows curved surfaces. Nothing is deleted. Only vertices farther "
                   "from both than twice the neighbours' own deviation move, so the surface keeps its scanner "
                   "noise. The guard: a vertex moves only where its neighbourhood fits its surface well for this "
                   "cloud's noise (the edge guard, raised to a multiple of the cloud's median), so edges and "
                   "corners stay sharp. A vertex the guard stops because its neighbourhood holds both faces of a "
                   "thin part, the vertex in neither, moves onto the nearer face (the second look). Edge guard 1, "
                   "1 plane scale, 0 sigmas, no quadrics and no second look project every vertex onto its plane, "
                   "as in the paper. Vertices whose neighbourhood is a line or a single point stay put. "
                   "Face normals are recomputed; point-cloud normals are left as they were.") +
               kCitation;
    case FP_PC_TWO_STAGE:
        return QString(
                   "The whole method: <i>Select Outliers by Local Density</i>, deletion of the selected vertices "
                   "(and of the faces using them), then <i>Project Points onto Local Fitting Planes</i> on what "
                   "is left. The log and the result report the paper's Table 1 figures: points before, after "
                   "each stage, the share removed and the time. MeshLab has no undo: for a first look, untick "
                   "<i>Delete the outliers</i> (they stay selected, the rest is projected) and delete the "
                   "selection yourself.") +
               kCitation;
    case FP_REMOVE_VERTEX_ATTRIBUTES:
        return "Deletes custom per-vertex attributes (those pymeshlab adds and reads, such as the "
               "<i>outlier_reason</i> the outlier filters write), freeing their memory: they are otherwise "
               "saved with the mesh as extra PLY properties and, in MeshLab 2025.07, never freed, even when "
               "the mesh is closed. Names separated by commas; empty deletes them all.";
    default: assert(0); return QString();
    }
}

FilterPcOutlierPlugin::FilterClass FilterPcOutlierPlugin::getClass(const QAction* action) const {
    switch (ID(action)) {
    case FP_PC_DENSITY_SELECT: return FilterClass(Selection + PointSet);
    case FP_PC_PLANE_PROJECT: return FilterClass(Smoothing + PointSet);
    case FP_PC_TWO_STAGE: return FilterClass(Cleaning + PointSet);
    case FP_REMOVE_VERTEX_ATTRIBUTES: return FilterClass(Cleaning);
    default: assert(0); return Other;
    }
}

FilterPlugin::FilterArity FilterPcOutlierPlugin::filterArity(const QAction*) const { return SINGLE_MESH; }

int FilterPcOutlierPlugin::getPreConditions(const QAction*) const { return MeshModel::MM_NONE; }

int FilterPcOutlierPlugin::getRequirements(const QAction* action) {
    return ID(action) == FP_PC_DENSITY_SELECT ? int(MeshModel::MM_VERTQUALITY) : int(MeshModel::MM_NONE);
}

int FilterPcOutlierPlugin::postCondition(const QAction* action) const {
    switch (ID(action)) {
    case FP_PC_DENSITY_SELECT: return MeshModel::MM_VERTFLAGSELECT | MeshModel::MM_VERTQUALITY;
    case FP_PC_PLANE_PROJECT: return MeshModel::MM_VERTCOORD | MeshModel::MM_FACENORMAL | MeshModel::MM_VERTNORMAL;
    case FP_PC_TWO_STAGE: return MeshModel::MM_GEOMETRY_AND_TOPOLOGY_CHANGE;
    case FP_REMOVE_VERTEX_ATTRIBUTES: return MeshModel::MM_NONE;
    default: assert(0); return MeshModel::MM_NONE;
    }
}

RichParameterList FilterPcOutlierPlugin::initParameterList(const QAction* action, const MeshModel& model) {
    RichParameterList parameters;
    // A mesh that carries its scanner's camera (a PLY range map, an aligned raster) is cleaned with it.
    const bool has_camera = model.cm.shot.IsValid();
    const Point3m camera = has_camera ? model.cm.shot.GetViewPoint() : Point3m(0, 0, 0);
    auto addStage1 = [&parameters, has_camera, camera]() {
        parameters.addParam(RichInt("k_neighbors", pco::DensityParams{}.k_neighbors, "Neighbours (k)",
                                    "Number of nearest neighbours used to estimate the local density (the vertex "
                                    "itself not counted). The paper uses 50-80. Detached clusters of more than "
                                    "about k/2 points look dense to LD; the group test below catches them."));
        // A plain float, not a slider: pymeshlab silently clamps slider values into their range.
        parameters.addParam(RichFloat(
            "prob_threshold", 0.0, "Outlier probability threshold (0 = automatic)",
            "A vertex is an outlier when pro = 1 - LD >= this threshold. pro is scale-free (no length unit): "
            "surface points sit near 0.6-0.7, isolated points near 1. 0 picks the threshold: with the Surroundings "
            "scale 1 - exp(-4) = 0.9817 for every cloud (a vertex whose nearest neighbours are 4 times farther "
            "than the spacing around it); with the other scales median(pro) + 4 robust standard deviations of "
            "this cloud. The value used is logged."));
        parameters.addParam(RichEnum(
            "density_scale", static_cast<int>(pco::DensityParams{}.density_scale), densityScaleNames(),
            "Distance scale in LD",
            "The length that divides neighbour distances in LD. Surroundings (the default): LD over the 3 "
            "nearest neighbours, divided by the spacing of the densest part of the k neighbours; safe on "
            "scans, where density falls with range and rows stretch at grazing angles; a sparse vertex that "
            "lies on the plane of that densest part (or on its quadric, where the part clearly curves) is a "
            "sparser stretch of the same surface and is judged by its own spacing instead. Neighborhood: the mean "
            "spacing of the vertex's k neighbours. Global: the mean spacing of the whole cloud. Point: the "
            "vertex's own mean neighbour distance, the paper read literally; it makes pro almost constant "
            "(at most 1 - 1/e) and cannot separate outliers."));
        parameters.addParam(RichInt(
            "min_component_size", pco::DensityParams{}.min_component_size, "Smallest kept group (points)",
            "Vertices that their density keeps are linked to those of their 8 nearest neighbours that it keeps "
            "too, are mutual neighbours and lie closer than twice the local spacing (a vertex whose density "
            "selects it links to none, so uniform strays do not join into a large group). A linked group other than the largest is selected when it "
            "has fewer vertices than this, stands apart (its vertices' nearest neighbours lie in it), fills "
            "a volume rather than a line or a sheet, and lies farther than 4 spacings from any part of the scene "
            "that is kept (a tree crown a few spacings over the ground seen from the air stays) or inside a "
            "volume of kept points (a few leaves of a canopy stay); a group of 1 to 3 vertices also stays when it "
            "lies on the sheet of its dense neighbours (a lone point in a gap of the sampling): small blobs "
            "floating free (birds, insects) that look dense to LD. Larger, linear or flat groups are kept "
            "however sparse or far they are. 0 turns this off."));
        parameters.addParam(RichBool(
            "use_viewpoint", has_camera, "Use the scanner position",
            "For a scan from one station: a vertex whose 3 nearest neighbours differ from it in range, seen from "
            "the viewpoint, by more than 3 angular steps (estimated from the cloud) times its range is selected "
            "as a veil point: mixed pixels along depth edges, dust, sky returns; from 2 steps on where its 10 "
            "nearest neighbours lie on a sheet along the line of sight, as a veil does, and from 1 step on where no "
            "neighbour on an adjacent ray lies at its range and its 50 neighbours lie nearly flat (not a canopy's "
            "volume) or fewer than 15 % of them are continued so (the veil behind a canopy, whose leaves adjacent "
            "rays continue), or where none of its 8 nearest rays continues its range (within a step, flat or in a "
            "straight line with the ray beyond; two rays that continue only each other do not count) and its 50 "
            "neighbours lie flatter still. On by default when the mesh "
            "carries a camera. Costs thin, sparsely hit structures (wires) some points; not for airborne or "
            "merged scans."));
        parameters.addParam(RichPosition("viewpoint", camera, "Scanner position",
                                         "Where the scanner stood (the mesh's camera when it has one)."));
        parameters.addParam(RichBool(
            "estimate_viewpoint", pco::DensityParams{}.estimate_viewpoint, "Estimate the scanner position",
            QString("Without the scanner position: find it from the sampling (a scan from one station spaces its "
                    "points one angular step times their range apart) and, where one station explains the sampling "
                    "within 5 %, run the veil test from there. The log says what was found; airborne, merged and "
                    "evenly sampled clouds, and clouds of fewer than %1 points, have no such station and are judged "
                    "without the veil test.").arg(pco::kViewpointMinFitPoints)));
    };
    auto addGuards = [&parameters] {
        parameters.addParam(RichFloat(
            "max_surface_variation", pco::PlaneParams{}.max_surface_variation, "Edge guard (max surface variation)",
            "A vertex moves only where its neighbourhood is smooth: the residual variance of its fit (the quadric's, "
            "or the plane's l0 without quadrics) over the neighbours' spread l0 + l1 + l2 at most this value, "
            "raised with the scanner's noise (next parameter). Keeps edges and corners sharp. 1, with 1 plane "
            "scale, 0 sigmas, no quadrics and no second look below, projects every vertex, as in the paper."));
        parameters.addParam(RichFloat(
            "noise_guard_factor", pco::PlaneParams{}.noise_guard_factor, "Guard follows the noise (factor)",
            "The edge guard rises to this many times the cloud's median surface variation when the scanner's "
            "noise alone makes flat patches score above it, so attached outliers on noisy scans are still "
            "pulled back; the value used is logged. 0 keeps the edge guard fixed."));
        parameters.addParam(RichFloat(
            "plane_guard_factor", pco::PlaneParams{}.plane_guard_factor, "Plane guard (factor)",
            "With quadrics, a vertex also stays where its plane fits this many times worse than the cloud's median "
            "plane does (and worse than the edge guard's bound): a quadric over a few neighbours bends round a "
            "sharp edge, and would round it off at low noise; the value used is logged. 0: the quadric's edge guard "
            "alone."));
        parameters.addParam(RichInt(
            "plane_scales", pco::PlaneParams{}.plane_scales, "Plane scales",
            "Each vertex's plane is the flattest of those fitted to its k, 2k, ... this many times k nearest "
            "neighbours: larger neighbourhoods average strong noise away, the smallest keeps edges, thin parts "
            "and detail. 1 uses k only, as in the paper."));
        parameters.addParam(RichFloat(
            "min_deviation_sigmas", pco::PlaneParams{}.min_deviation_sigmas, "Move only beyond (noise sigmas)",
            "A vertex moves only when it lies farther from its plane than this many of its neighbours' own "
            "deviations from that plane: vertices within the surface's noise stay where the scanner put them, "
            "attached outliers come back. 0 moves every vertex the edge guard lets through; with an edge guard "
            "of 1 and 1 plane scale that is the paper's projection."));
        parameters.addParam(RichBool(
            "fit_quadrics", pco::PlaneParams{}.fit_quadrics, "Fit quadrics (curved surfaces)",
            "Also fits a quadric over each vertex's plane: a vertex moves onto it only when it lies off both, "
            "and the edge guard reads the quadric's residual, which curvature does not raise, so attached "
            "outliers come back on curved scans without the projection flattening them. Off: planes alone, as "
            "in the paper (then an edge guard of 0.02 was the default)."));
        parameters.addParam(RichBool(
            "thin_parts", pco::PlaneParams{}.thin_parts, "Second look at thin parts",
            "A vertex whose neighbourhood fails the edge guard because it holds both faces of a thin part (two "
            "parallel sheets of neighbours, the vertex in neither) moves onto the nearer face when it lies off it "
            "by more than the sigmas above: outliers pushed into a thin plate come back. Vertices of either face, "
            "and at edges, stay. And a vertex whose own fit crosses both faces of a thin part (a plate thinner "
            "than its sample spacing) goes by the nearer face: it stays on it, or moves onto it. Off: neither "
            "look, as in the paper."));
        parameters.addParam(RichBool(
            "neighbour_surfaces", pco::PlaneParams{}.neighbour_surfaces, "Check against the neighbours' surfaces",
            "A vertex its own fit leaves in place (other outliers beside it pulled that fit) moves when most of "
            "its nearest neighbours with surfaces at least as smooth as its own have it 3 to 20 of their sigmas "
            "off: onto the nearest such surface (farther off, it is on a surface of its own: a frame, a ledge). "
            "Groups of attached outliers come back at high noise. "
            "Off: only each vertex's own fit decides, as in the paper."));
    };
    switch (ID(action)) {
    case FP_REMOVE_VERTEX_ATTRIBUTES:
        parameters.addParam(RichString("attribute_names", "", "Attributes",
                                       "Names of the custom per-vertex attributes to delete, separated by commas; "
                                       "empty: all of them."));
        break;
    case FP_PC_DENSITY_SELECT: addStage1(); break;
    case FP_PC_PLANE_PROJECT:
        parameters.addParam(RichInt("k_neighbors", pco::PlaneParams{}.k_neighbors, "Neighbours (k)",
                                    "Number of nearest neighbours whose least-squares plane the vertex is "
                                    "projected onto (the vertex itself not counted; at least 3). The paper uses 10."));
        addGuards();
        break;
    case FP_PC_TWO_STAGE:
        addStage1();
        parameters.addParam(RichInt("plane_k_neighbors", pco::PlaneParams{}.k_neighbors, "Plane neighbours (stage 2 k)",
                                    "Neighbours of the plane fit of stage 2 (at least 3; the paper uses 10)."));
        addGuards();
        parameters.addParam(RichBool("project", true, "Run stage 2 (projection)",
                                     "Project the remaining points onto their local surfaces after deleting "
                                     "the outliers. Off: stage 1 only."));
        parameters.addParam(RichBool("delete_outliers", true, "Delete the outliers",
                                     "Off: the outliers stay, selected and unmoved, with pro as vertex quality and "
                                     "the per-vertex attribute outlier_reason (" PCO_REASON_LEGEND "), so "
                                     "they can be looked at before Delete Selected Vertices; the other vertices are "
                                     "projected as when they are deleted."));
        break;
    default: assert(0);
    }
    return parameters;
}

std::map<std::string, QVariant> FilterPcOutlierPlugin::applyFilter(const QAction* action,
                                                                   const RichParameterList& parameters,
                                                                   MeshDocument& md, unsigned int&,
                                                                   vcg::CallBackPos* cb) {
    MeshModel* model = md.mm();
    if (model == nullptr) throw MLException("No mesh is open");
    switch (ID(action)) {
    case FP_PC_DENSITY_SELECT: return selectByDensity(parameters, *model, cb);
    case FP_PC_PLANE_PROJECT: return projectOntoPlanes(parameters, *model, cb);
    case FP_PC_TWO_STAGE: return removeTwoStage(parameters, *model, cb);
    case FP_REMOVE_VERTEX_ATTRIBUTES: return removeVertexAttributes(parameters, *model);
    default: wrongActionCalled(action);
    }
    return {};
}

std::map<std::string, QVariant> FilterPcOutlierPlugin::selectByDensity(const RichParameterList& parameters,
                                                                       MeshModel& model, vcg::CallBackPos* cb) {
    const QString name = filterName(FP_PC_DENSITY_SELECT);
    requireVertices(model, 2, "outlier selection needs at least 2");
    const pco::DensityParams params = densityParams(parameters);
    const double requested = parameters.getFloat("prob_threshold");
    requireMemory(name, model, pco::estimatedWorkingBytes(model.cm.vn, params, pco::PlaneParams{}, false));
    std::vector<double> xyz = mesh_bridge::vertexCoordinates(model.cm);
    const Window window(model.cm);
    const pco::Stage1Selection stage1 = guarded(name, [&] {
        return pco::selectOutliers(window.view(xyz), params, requested, progressFor(cb, "Local density (stage 1)"));
    });
    const Stage1Summary summary(stage1.reasons, stage1.density, stage1.threshold, requested);

    mesh_bridge::writeVertexQuality(model, pco::outlierScore(stage1.density, stage1.reasons));
    writeReasons(model.cm, stage1.reasons);
    if (!window.margin.empty()) {
        mesh_bridge::writeVertexAttribute(model.cm, kExactAttribute, asDoubles(pco::exactReasons(stage1.density, stage1.reasons)));
        mesh_bridge::writeVertexAttribute(model.cm, kReachAttribute, stage1.density.reach);
    }
    const int selected = mesh_bridge::selectVertices(model.cm, pco::removedMask(stage1.reasons));
    if (!summary.estimateText().isEmpty()) log("%s", qUtf8Printable(summary.estimateText()));
    log("Selected %d of %d vertices as outliers (k = %d): %s (per-vertex attribute %s: " PCO_REASON_LEGEND ")",
        selected, model.cm.vn, params.k_neighbors, qUtf8Printable(summary.text()), kReasonAttribute);
    std::map<std::string, QVariant> results{{"outlier_number", selected}};
    summary.addTo(results);
    return results;
}

std::map<std::string, QVariant> FilterPcOutlierPlugin::projectOntoPlanes(const RichParameterList& parameters,
                                                                         MeshModel& model, vcg::CallBackPos* cb) {
    const QString name = filterName(FP_PC_PLANE_PROJECT);
    requireVertices(model, 4, "plane projection needs at least 4");
    pco::PlaneParams params;
    params.k_neighbors = parameters.getInt("k_neighbors");
    readPlaneGuards(parameters, params);
    requireMemory(name, model, pco::estimatedProjectionBytes(model.cm.vn));
    std::vector<double> xyz = mesh_bridge::vertexCoordinates(model.cm);
    const Window window(model.cm);
    const pco::Projection projection = guarded(name, [&] {
        return pco::projectToLocalPlanes(window.view(xyz), params, progressFor(cb, "Plane projection"));
    });
    mesh_bridge::setVertexCoordinates(model, projection.xyz);
    if (!window.margin.empty()) {
        mesh_bridge::writeVertexAttribute(model.cm, kExactAttribute, asDoubles(projection.exact));
        mesh_bridge::writeVertexAttribute(model.cm, kVariationAttribute, projection.variation);
        mesh_bridge::writeVertexAttribute(model.cm, kPlaneVariationAttribute, projection.plane_variation);
        writeSheetTargets(model.cm, projection.sheet_xyz);
    }
    const int moved = static_cast<int>(projection.moved);
    log("Projected %d of %d vertices onto their local %s (k = %d, %d scales, guard %.4f, plane guard %.4f: the "
        "others lie within the noise or at edges and corners)",
        moved, model.cm.vn, params.fit_quadrics ? "quadrics" : "planes", params.k_neighbors, params.plane_scales,
        projection.guard, projection.plane_guard);
    return {{"moved_number", moved}, {"surface_variation_guard", projection.guard},
            {"plane_variation_guard", projection.plane_guard}};
}

std::map<std::string, QVariant> FilterPcOutlierPlugin::removeTwoStage(const RichParameterList& parameters,
                                                                      MeshModel& model, vcg::CallBackPos* cb) {
    const QString name = filterName(FP_PC_TWO_STAGE);
    const auto start = std::chrono::steady_clock::now();
    requireVertices(model, 2, "outlier removal needs at least 2");
    const pco::DensityParams params = densityParams(parameters);
    const double requested = parameters.getFloat("prob_threshold");
    const bool project = parameters.getBool("project");
    const bool delete_outliers = parameters.getBool("delete_outliers");
    pco::PlaneParams plane;
    plane.k_neighbors = parameters.getInt("plane_k_neighbors");
    readPlaneGuards(parameters, plane);
    requireMemory(name, model, pco::estimatedWorkingBytes(model.cm.vn, params, plane, project));

    std::vector<double> xyz = mesh_bridge::vertexCoordinates(model.cm);
    const int input_number = model.cm.vn;
    const Window window(model.cm);
    if (!window.margin.empty() && delete_outliers)
        throw MLException(name + ": a tile (per-vertex attribute " + kMarginAttribute + ") keeps its outliers for "
                          "the tiled run to delete: untick Delete the outliers");
    // The core runs both stages before the mesh is touched, so a failure leaves it as it was.
    const pco::TwoStageResult result = guarded(name, [&] {
        return pco::removeOutliersTwoStage(window.view(xyz), params, requested, plane, project,
                                           progressFor(cb, "Outlier removal"));
    });
    const Stage1Summary summary(result.reasons, result.density, result.threshold, requested);
    const int projected_number = static_cast<int>(result.projected);

    mesh_bridge::writeVertexQuality(model, pco::outlierScore(result.density, result.reasons));
    const int outlier_number = mesh_bridge::selectVertices(model.cm, result.outliers);
    mesh_bridge::Deleted deleted;
    if (delete_outliers) {
        deleted = mesh_bridge::deleteSelectedVertices(model);
        if (project) mesh_bridge::setVertexCoordinates(model, result.kept_xyz);
    } else {
        writeReasons(model.cm, result.reasons);
        if (project) mesh_bridge::setVertexCoordinates(model, keptMovedInPlace(xyz, result.outliers, result.kept_xyz));
        if (!window.margin.empty()) {
            mesh_bridge::writeVertexAttribute(model.cm, kExactAttribute, asDoubles(result.exact));
            mesh_bridge::writeVertexAttribute(model.cm, kReachAttribute, result.density.reach);
            if (project) mesh_bridge::writeVertexAttribute(model.cm, kPlaneExactAttribute, asDoubles(result.plane_exact));
            std::vector<double> variation(result.outliers.size(), std::numeric_limits<double>::quiet_NaN());
            std::vector<double> plane_variation(variation);
            for (std::size_t i = 0, row = 0; i < variation.size() && !result.variation.empty(); ++i)
                if (!result.outliers[i]) {
                    variation[i] = result.variation[row];
                    plane_variation[i] = result.plane_variation[row++];
                }
            mesh_bridge::writeVertexAttribute(model.cm, kVariationAttribute, variation);
            mesh_bridge::writeVertexAttribute(model.cm, kPlaneVariationAttribute, plane_variation);
            if (!result.sheet_xyz.empty()) {
                writeSheetTargets(model.cm, keptMovedInPlace(xyz, result.outliers, result.sheet_xyz));
                mesh_bridge::writeVertexAttribute(model.cm, kSheetExactAttribute, asDoubles(result.sheet_exact));
            }
        }
    }
    const double seconds = secondsSince(start);
    const int stage1_number = input_number - outlier_number;
    const double removed_percentage = 100.0 * outlier_number / input_number;

    if (!summary.estimateText().isEmpty()) log("%s", qUtf8Printable(summary.estimateText()));
    if (delete_outliers)
        log("Stage 1 (local density, k = %d): %d -> %d vertices (%s), %d faces deleted", params.k_neighbors,
            input_number, stage1_number, qUtf8Printable(summary.text()), deleted.faces);
    else
        log("Stage 1 (local density, k = %d): %d of %d vertices selected as outliers (%s), left in place "
            "(per-vertex attribute %s)",
            params.k_neighbors, outlier_number, input_number, qUtf8Printable(summary.text()), kReasonAttribute);
    if (project)
        log("Stage 2 (projection onto %s, k = %d, %d scales, guard %.4f, plane guard %.4f): %d of %d vertices "
            "projected (the others lie within the noise or at edges and corners)",
            plane.fit_quadrics ? "quadrics" : "planes", plane.k_neighbors, plane.plane_scales, result.guard,
            result.plane_guard, projected_number, stage1_number);
    log("%s %.2f%% of the points in %.3f s", delete_outliers ? "Removed" : "Selected", removed_percentage, seconds);
    std::map<std::string, QVariant> results{{"input_vertex_number", input_number},
                                            {"outlier_number", outlier_number},
                                            {"stage1_vertex_number", stage1_number},
                                            {"stage2_vertex_number", stage1_number},
                                            {"deleted_face_number", deleted.faces},
                                            {"projected_number", projected_number},
                                            {"surface_variation_guard", result.guard},
                                            {"plane_variation_guard", result.plane_guard},
                                            {"removed_percentage", removed_percentage},
                                            {"time_seconds", seconds}};
    summary.addTo(results);
    return results;
}

MESHLAB_PLUGIN_NAME_EXPORTER(FilterPcOutlierPlugin)

std::map<std::string, QVariant> FilterPcOutlierPlugin::removeVertexAttributes(const RichParameterList& parameters,
                                                                              MeshModel& model) {
    const std::vector<std::string> present = mesh_bridge::vertexAttributeNames(model.cm);
    std::vector<std::string> doomed;
    for (QString name : parameters.getString("attribute_names").split(',', Qt::SkipEmptyParts)) {
        name = name.trimmed();
        if (name.isEmpty()) continue;
        if (std::find(present.begin(), present.end(), name.toStdString()) == present.end())
            throw MLException(QString("%1: the mesh has no custom per-vertex attribute named '%2'")
                                  .arg(filterName(FP_REMOVE_VERTEX_ATTRIBUTES), name));
        if (std::find(doomed.begin(), doomed.end(), name.toStdString()) == doomed.end())
            doomed.push_back(name.toStdString());
    }
    if (doomed.empty()) doomed = present;
    for (const std::string& name : doomed) mesh_bridge::deleteVertexAttribute(model.cm, name);
    log("Removed %d custom per-vertex attributes", static_cast<int>(doomed.size()));
    return {{"removed_number", static_cast<int>(doomed.size())}};
}
