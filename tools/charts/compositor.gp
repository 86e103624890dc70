# Compositor bench chart: warp error against time per frame (issue 6).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/compositor.gp
# Reads dir/compositor.csv (bench_compositor / hmd-composite --bench DIR),
# writes dir/compositor.png: each mesh grid as a point (GPU ms, warp error p99
# and max in panel px, log scale), the driver's mesh, the per-pixel pass and the blit floor
# as vertical lines, the 0.5 px target as a horizontal one.
if (!exists("dir")) dir = "build/bench"
csv = dir."/compositor.csv"
set datafile separator ","
set terminal pngcairo size 1000,650 noenhanced
set output dir."/compositor.png"
set title "Compositor on one Vive frame (2160x1200): warp error vs GPU time"
set xlabel "GPU time per frame (ms, median)"
set ylabel "warp error vs the exact map (panel px)"
set logscale y
set grid
set key bottom left
ref_ms = 0; copy_ms = 0
stats csv using ((strcol(1) eq "reference") ? $3 : 1/0) nooutput
ref_ms = STATS_max
stats csv using ((strcol(1) eq "blit") ? $3 : 1/0) nooutput
copy_ms = STATS_max
set arrow 1 from ref_ms, graph 0 to ref_ms, graph 1 nohead lc rgb "#cc3333" dt 2
set label 1 sprintf("per-pixel %.1f ms (exact; default on a CPU device)", ref_ms) at ref_ms, graph 0.95 right offset -0.5,0 tc rgb "#cc3333"
set arrow 2 from copy_ms, graph 0 to copy_ms, graph 1 nohead lc rgb "#333333" dt 3
set label 2 sprintf("blit floor %.2f ms", copy_ms) at copy_ms, graph 0.88 left offset 0.5,0
set arrow 3 from graph 0, first 0.5 to graph 1, first 0.5 nohead lc rgb "#3366cc" dt 4
set xrange [0:*]
plot csv using ((strcol(1) eq "mesh") ? $3 : 1/0):8 skip 1 with linespoints pt 7 lc rgb "#228833" title "mesh: warp error p99", \
     csv using ((strcol(1) eq "mesh") ? $3 : 1/0):7 skip 1 with linespoints pt 5 lc rgb "#88bb44" title "mesh: warp error max", \
     csv using ((strcol(1) eq "mesh") ? $3 : 1/0):8:(sprintf("%d", $2)) skip 1 with labels offset 0,1 notitle, \
     csv using ((strcol(1) eq "driver") ? $3 : 1/0):8 skip 1 with points pt 9 ps 2 lc rgb "#aa3377" title "driver's culled mesh: p99", \
     csv using ((strcol(1) eq "driver") ? $3 : 1/0):7 skip 1 with points pt 8 ps 2 lc rgb "#aa3377" title "driver's culled mesh: max"
