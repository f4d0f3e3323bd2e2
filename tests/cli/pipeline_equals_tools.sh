#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Proves that a shipped pipeline's outputs equal running the same tools one by
# one from the shell (issue 8): the pipeline passes volumes in memory, the
# shell through float32 NRRD files, which keep every sample exactly (and the
# geometry to about 16 digits), so results must be identical: images byte for
# byte, volumes and decoded streams to float rounding (rtol 1e-6).
# usage: pipeline_equals_tools.sh PIPELINE BIN COMPARE WORK PIPELINES_DIR DATA_DIR
set -euo pipefail
pipeline=$1 bin=$2 compare=$3 work=$4 specs=$5 data=$6
rm -rf "$work" && mkdir -p "$work/pipeline" "$work/tools"
cd "$work"
run() { "$bin/fovea-pipeline" run "$specs/$pipeline.json" --plan estimate --quiet --set output_dir=pipeline "$@"; }
same_bytes() { cmp -s "$1" "$2" || { echo "FAIL: $1 differs from $2"; exit 1; }; }
same_volume() { "$compare" "$1" "$2" --rtol 1e-6 --atol 1e-6 --ignore-metadata || { echo "FAIL: $1 differs from $2"; exit 1; }; }

case $pipeline in
  slice-interpolation)
    in=$data/ct_chest_ctchest4.nrrd
    run --input "$in" --set iso.clamp=true
    "$bin/resample-iso" "$in" --method auto --clamp --type int16 --compress --plan estimate --quiet -o tools/ct_chest_ctchest4_iso.nrrd
    same_volume pipeline/ct_chest_ctchest4_iso.nrrd tools/ct_chest_ctchest4_iso.nrrd
    ;;
  xray-preview)
    in=$data/ct_chest_ctchest4.nrrd
    ct=(--offset 1024 --detector 96)
    # The lateral view keeps the default detector, whose columns at the volume's faces are the
    # ones a geometry rounded through NRRD text could flip (projection.cpp: zero_outside_volume).
    run --input "$in" --set frontal.offset=1024 --set lateral.offset=1024 --set progressive.offset=1024 \
        --set frontal.detector=96 --set progressive.detector=96 --set iso.save='{stem}_iso.nrrd' --report report.json
    # The frontal steps see the same volume with the same spectrum options: the progressive one
    # reuses the frontal one's 3-D spectrum (and its images still equal the tools'). The lateral
    # view needs its own: --premultiply auto premultiplies x and z for the frontal view (rays
    # along y sample whole bins on y) and y and z for the lateral one.
    reused() { grep -o 'reused from an earlier step' "$1" | wc -l; }
    [ "$(reused report.json)" = 1 ] || { echo "FAIL: expected 1 step to reuse the spectrum, got $(reused report.json)"; exit 1; }
    # Another padding for the progressive view: a different spectrum, so nothing may be reused.
    "$bin/fovea-pipeline" run "$specs/$pipeline.json" --plan estimate --quiet --set output_dir=pipeline-pad --input "$in" \
        --set frontal.offset=1024 --set lateral.offset=1024 --set progressive.offset=1024 --set progressive.pad=0.3 \
        --set frontal.detector=96 --set progressive.detector=96 --report report-pad.json
    [ "$(reused report-pad.json)" = 0 ] || { echo "FAIL: a spectrum was reused across different paddings"; exit 1; }
    same_bytes pipeline-pad/ct_chest_ctchest4_lateral.png pipeline/ct_chest_ctchest4_lateral.png
    "$bin/resample-iso" "$in" --method freq --plan estimate --quiet -o tools/iso.nrrd
    "$bin/fvr-project" tools/iso.nrrd --view 0,0 "${ct[@]}" --plan estimate --quiet -o tools/frontal.png
    "$bin/fvr-project" tools/iso.nrrd --view 90,0 --offset 1024 --plan estimate --quiet -o tools/lateral.png
    "$bin/wavelet-preview" tools/iso.nrrd --view 0,0 "${ct[@]}" --stream tools/frontal.fws --plan estimate --quiet \
        -o tools/frontal_progressive.png
    same_volume pipeline/ct_chest_ctchest4_iso.nrrd tools/iso.nrrd
    same_bytes pipeline/ct_chest_ctchest4_frontal.png tools/frontal.png
    same_bytes pipeline/ct_chest_ctchest4_lateral.png tools/lateral.png
    # The stream's header holds the detector geometry, which the shell path reads
    # back from NRRD text (about 16 digits): compare what a client decodes from it.
    for level in 0 3; do
      for side in pipeline/ct_chest_ctchest4_frontal tools/frontal; do
        "$bin/wavelet-preview" --decode $side.fws --level $level --quiet -o ${side}_decoded_L$level.nrrd
      done
      same_volume pipeline/ct_chest_ctchest4_frontal_decoded_L$level.nrrd tools/frontal_decoded_L$level.nrrd
    done
    for level in 0 1 2 3; do
      same_bytes pipeline/ct_chest_ctchest4_frontal_progressive_L$level.png tools/frontal_progressive_L$level.png
    done
    ;;
  registration-resampling)
    in=$data/mr_epi_oblique_aniso_vox.nrrd ref=$data/mr_brain_pd_oblique_series.nrrd tfm=$specs/data/example-rigid.tfm
    run --input "$in" --set vars.transform="$tfm" --set vars.reference="$ref"
    "$bin/rotate-scaled" "$in" --transform "$tfm" --reference "$ref" --method auto --plan estimate --quiet -o tools/registered.nrrd
    "$bin/fovea-check-image" tools/registered.nrrd --reference "$ref" --mode checkerboard --quiet -o tools/check.png
    same_volume pipeline/mr_epi_oblique_aniso_vox_registered.nrrd tools/registered.nrrd
    same_bytes pipeline/mr_epi_oblique_aniso_vox_check.png tools/check.png
    ;;
  *) echo "unknown pipeline $pipeline"; exit 2 ;;
esac
echo "$pipeline: pipeline outputs equal the tools run one by one"
