#!/bin/sh
# Issue 13's re-plan target as the user sees it: the wall time of
# `robodraw run JOB --until check` after only placement.rotation_deg changed
# (map, spline, timing, transform and check rerun; mesh … flatten are cache
# hits). Each run gets a rotation never used before, so nothing downstream of
# map is a hit. Needs hyperfine and a release build:
#
#   cargo build --release && sh benches/replan.sh            # the rabbit
#   ROBODRAW_EXTRA_MESHES=../shared/meshes sh benches/replan.sh   # + the bunny
#
# Note `uptime` beside every figure: the 2-core VM is shared with builds.
set -eu
repo=$(cd "$(dirname "$0")/.." && pwd)
bin=${ROBODRAW:-$repo/target/release/robodraw}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed -e "s#\.\./examples#$repo/examples#" -e 's/^size_mm = 40.*/size_mm = 40\nrotation_deg = 0/' \
    "$repo/jobs/rabbit.toml" > "$dir/rabbit.toml"
jobs=rabbit
if [ -n "${ROBODRAW_EXTRA_MESHES:-}" ]; then
    # tests/real_meshes.rs's bunny case.
    cat > "$dir/bunny.toml" <<TOML
[object]
mesh = "$(cd "$ROBODRAW_EXTRA_MESHES" && pwd)/stanford-bunny.obj"
units = "m"
[pattern]
file = "$repo/examples/smiley.svg"
[placement]
anchor = { point_mm = [-25.3, 126.2, 11.5] }
size_mm = 30
rotation_deg = 0
[pose.fixed]
position_mm = [650, -150, 24]
quaternion = [0.7071067811865476, 0.7071067811865476, 0, 0]
TOML
    jobs="rabbit bunny"
fi
echo 0 > "$dir/n"
# A fresh rotation: 0.001°, 0.002°, … (one the cache has never seen).
cat > "$dir/flip.sh" <<EOS
n=\$((\$(cat $dir/n) + 1)); echo \$n > $dir/n
sed -i "s/^rotation_deg = .*/rotation_deg = \$(awk "BEGIN { print \$n / 1000 }")/" "\$1"
EOS
uptime
for j in $jobs; do
    "$bin" run "$dir/$j.toml" --cache "$dir/cache" --until check > /dev/null 2>&1
    hyperfine -N --warmup 3 --runs "${RUNS:-30}" --prepare "sh $dir/flip.sh $dir/$j.toml" \
        "$bin run $dir/$j.toml --cache $dir/cache --until check --json"
    # Per stage, one more re-plan.
    sh "$dir/flip.sh" "$dir/$j.toml"
    "$bin" run "$dir/$j.toml" --cache "$dir/cache" --until check --json 2>/dev/null |
        sed -n 's/.*"seconds":\([0-9.e-]*\),"stage":"\([a-z]*\)".*/\2 \1/p' | tr '\n' ' '
    echo
    uptime
done
