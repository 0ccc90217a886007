#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
#
# Prints the path of a MeshLab 2025.07 source tree (the directory holding src/common and
# src/vcglib), fetching it into a cache on first use. Sources, in order:
#   1. $MESHLAB_SRC, if set (a tree you already have);
#   2. Debian sid's source package meshlab 2025.07~dfsg, through a private apt configuration
#      that never touches the system's apt sources;
#   3. a git clone of upstream's tag MeshLab-2025.07 with submodules (needs internet).
# The tree is checked: ML_VERSION must read 2025.07 and the Debian tarball's sha256 must match.
set -euo pipefail

readonly ML_VERSION_WANTED="2025.07"
readonly ORIG_TARBALL="meshlab_2025.07~dfsg.orig.tar.xz"
readonly ORIG_SHA256="d22c98d362f2a284e481af8dbfc272b2222f5b9c67b3cf8bec57d1c3161886f4"
readonly CACHE_DIR="${MESHLAB_SRC_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/pymeshlab_ext}"

log() { echo "fetch_meshlab_sources: $*" >&2; }
die() { log "error: $*"; exit 1; }

check_tree() {
    local tree="$1"
    [[ -f "$tree/src/common/plugins/interfaces/filter_plugin.h" ]] \
        || die "$tree is not a MeshLab source tree (no src/common/plugins/interfaces/filter_plugin.h)"
    [[ -d "$tree/src/vcglib/vcg" ]] || die "$tree has no src/vcglib/vcg (submodules missing?)"
    local version
    version="$(tr -d '[:space:]' < "$tree/ML_VERSION")"
    [[ "$version" == "$ML_VERSION_WANTED" ]] || die "$tree is MeshLab $version, need $ML_VERSION_WANTED"
}

if [[ -n "${MESHLAB_SRC:-}" ]]; then
    check_tree "$MESHLAB_SRC"
    echo "$MESHLAB_SRC"
    exit 0
fi

readonly TREE="$CACHE_DIR/meshlab-$ML_VERSION_WANTED"
if [[ -f "$TREE/.complete" ]]; then
    check_tree "$TREE"
    echo "$TREE"
    exit 0
fi

mkdir -p "$CACHE_DIR"
tarball="$CACHE_DIR/$ORIG_TARBALL"

sha_ok() { [[ -f "$1" ]] && echo "$ORIG_SHA256  $1" | sha256sum --check --status; }

fetch_from_debian() {
    command -v apt-get >/dev/null || return 1
    local mirror work
    # Reuse the system's own Debian mirror; the suite is sid, where meshlab 2025.07 lives.
    mirror="$(awk '/^URIs:/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)"
    [[ -n "$mirror" ]] || mirror="$(awk '$1 == "deb" {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)"
    [[ -n "$mirror" ]] || return 1
    work="$(mktemp -d)"
    mkdir -p "$work/lists/partial" "$work/sources.list.d"
    echo "deb-src [trusted=yes] $mirror sid main" > "$work/sources.list.d/sid-src.list"
    local apt_opts=(-o "Dir::State::Lists=$work/lists" -o "Dir::Etc::SourceList=/dev/null"
                    -o "Dir::Etc::SourceParts=$work/sources.list.d" -o "APT::Sandbox::User=root")
    log "downloading $ORIG_TARBALL from Debian sid ($mirror)"
    apt-get "${apt_opts[@]}" -q update >&2 || true
    # The .dsc and .debian.tar.xz may 404; the orig tarball is all we need, so the exit code is
    # ignored and the tarball is checked instead.
    (cd "$work" && apt-get "${apt_opts[@]}" -q source --download-only meshlab >&2) || true
    [[ -f "$work/$ORIG_TARBALL" ]] && mv "$work/$ORIG_TARBALL" "$tarball"
    rm -rf "$work"
    sha_ok "$tarball"
}

fetch_from_git() {
    command -v git >/dev/null || return 1
    log "cloning upstream MeshLab-$ML_VERSION_WANTED (needs internet)"
    rm -rf "$TREE.partial"
    git clone -q --depth 1 --branch "MeshLab-$ML_VERSION_WANTED" --recurse-submodules \
        --shallow-submodules https://github.com/cnr-isti-vclab/meshlab.git "$TREE.partial" >&2 || return 1
    mv "$TREE.partial" "$TREE"
}

if sha_ok "$tarball" || fetch_from_debian; then
    log "unpacking $tarball"
    rm -rf "$TREE.partial" && mkdir -p "$TREE.partial"
    tar -xJf "$tarball" -C "$TREE.partial" --strip-components=1
    rm -rf "$TREE" && mv "$TREE.partial" "$TREE"
elif ! fetch_from_git; then
    die "no MeshLab $ML_VERSION_WANTED sources: set MESHLAB_SRC to a source tree"
fi

check_tree "$TREE"
touch "$TREE/.complete"
echo "$TREE"
