// SPDX-License-Identifier: GPL-3.0-or-later
// Copyright (C) 2026 The pymeshlab_ext authors
#pragma once

#include <common/plugins/interfaces/filter_plugin.h>

/// MeshLab filters for the two-stage point-cloud outlier removal of Ning et al. (2018).
class FilterPcOutlierPlugin : public QObject, public FilterPlugin {
    Q_OBJECT
    MESHLAB_PLUGIN_IID_EXPORTER(FILTER_PLUGIN_IID)
    Q_INTERFACES(FilterPlugin)

public:
    enum { FP_PC_DENSITY_SELECT, FP_PC_PLANE_PROJECT, FP_PC_TWO_STAGE, FP_REMOVE_VERTEX_ATTRIBUTES };

    FilterPcOutlierPlugin();

    QString pluginName() const override;
    QString filterName(ActionIDType filter) const override;
    QString pythonFilterName(ActionIDType filter) const override;
    QString filterInfo(ActionIDType filter) const override;
    FilterClass getClass(const QAction* action) const override;
    FilterArity filterArity(const QAction*) const override;
    int getPreConditions(const QAction*) const override;
    int getRequirements(const QAction* action) override;
    int postCondition(const QAction* action) const override;
    using FilterPlugin::initParameterList;
    RichParameterList initParameterList(const QAction* action, const MeshModel& m) override;
    std::map<std::string, QVariant> applyFilter(const QAction* action, const RichParameterList& parameters,
                                                MeshDocument& md, unsigned int& postConditionMask,
                                                vcg::CallBackPos* cb) override;

private:
    std::map<std::string, QVariant> selectByDensity(const RichParameterList& parameters, MeshModel& model,
                                                    vcg::CallBackPos* cb);
    std::map<std::string, QVariant> projectOntoPlanes(const RichParameterList& parameters, MeshModel& model,
                                                      vcg::CallBackPos* cb);
    std::map<std::string, QVariant> removeTwoStage(const RichParameterList& parameters, MeshModel& model,
                                                   vcg::CallBackPos* cb);
    std::map<std::string, QVariant> removeVertexAttributes(const RichParameterList& parameters, MeshModel& model);
};
