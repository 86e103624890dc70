# Charts for hmd-bench tracking6 (tools/lib/bench_tracking6.c).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/tracking6.gp
# Reads DIR/tracking6.csv, DIR/tracking6_loss.csv and DIR/tracking6_error_cost.csv,
# writes DIR/tracking6_*.png.

if (!exists("dir")) dir = "build/bench"
scn = dir . "/tracking6.csv"
loss = dir . "/tracking6_loss.csv"
ecost = dir . "/tracking6_error_cost.csv"

set terminal pngcairo size 1100,640 noenhanced font ",11"
set datafile separator ","
set key outside right top
set grid

scenes = "walk turns crouch yank"
# rows of method M, fusion F, predictor P in scene order (last column: scene index)
sel(m, f, p) = sprintf("< awk -F, 'BEGIN{split(\"%s\", sc, \" \"); for (i in sc) ix[sc[i]] = i - 1} NR > 1 && $1 == \"%s\" && $3 == \"%s\" && $4 == \"%s\" {print $0 \",\" ix[$2]}' '%s'", scenes, m, f, p, scn)

# 1. Position error per scene at 0, 20, 50 ms: track6 against light alone (held, extrapolated).
set output dir . "/tracking6_position.png"
set multiplot layout 1,2 title "Position error (mm) per scene: track6 (light poses + IMU, ESKF + adaptive), track6-ekf (every hit + IMU), the light alone"
set xtics ("walk" 0, "turns" 1, "crouch" 2, "yank" 3)
set xlabel "scene"
set logscale y
set ylabel "RMS |p - truth| (mm)"
set title "RMS"
plot sel("track6", "eskf", "adaptive") using 18:6 with linespoints lw 2 title "track6 0 ms", \
     sel("track6", "eskf", "adaptive") using 18:10 with linespoints lw 2 title "track6 20 ms", \
     sel("track6", "eskf", "adaptive") using 18:14 with linespoints lw 2 title "track6 50 ms", \
     sel("track6-ekf", "own", "own") using 18:6 with linespoints lw 2 dt 3 title "ekf 0 ms", \
     sel("track6-ekf", "own", "own") using 18:10 with linespoints lw 2 dt 3 title "ekf 20 ms", \
     sel("track6-ekf", "own", "own") using 18:14 with linespoints lw 2 dt 3 title "ekf 50 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:6 with linespoints lw 2 dt 2 title "light 0 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:10 with linespoints lw 2 dt 2 title "light 20 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:14 with linespoints lw 2 dt 2 title "light 50 ms"
set title "p99"
set ylabel "p99 |p - truth| (mm)"
plot sel("track6", "eskf", "adaptive") using 18:7 with linespoints lw 2 title "track6 0 ms", \
     sel("track6", "eskf", "adaptive") using 18:11 with linespoints lw 2 title "track6 20 ms", \
     sel("track6", "eskf", "adaptive") using 18:15 with linespoints lw 2 title "track6 50 ms", \
     sel("track6-ekf", "own", "own") using 18:7 with linespoints lw 2 dt 3 title "ekf 0 ms", \
     sel("track6-ekf", "own", "own") using 18:11 with linespoints lw 2 dt 3 title "ekf 20 ms", \
     sel("track6-ekf", "own", "own") using 18:15 with linespoints lw 2 dt 3 title "ekf 50 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:7 with linespoints lw 2 dt 2 title "light 0 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:11 with linespoints lw 2 dt 2 title "light 20 ms", \
     sel("light-hold", "eskf", "adaptive") using 18:15 with linespoints lw 2 dt 2 title "light 50 ms"
unset multiplot

# 2. Orientation error at 20 ms per scene, fusion x predictor.
set output dir . "/tracking6_orientation.png"
set title "Orientation error at 20 ms (RMS, deg): orientation fusion x predictor, light-corrected by track6"
set ylabel "RMS angle to truth (deg)"
plot for [f in "eskf mahony"] for [p in "adaptive const-vel hold"] sel("track6", f, p) using 18:12 with linespoints lw 2 title f . " " . p

# 3. Light lost: error at the end of the loss against what the filter said.
unset logscale y
set output dir . "/tracking6_loss.png"
set title "Light lost (walk), track6 and track6-ekf: position error at the end of the loss, the filter's sigma, the step when light returns"
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set xtics rotate by -20
set ylabel "mm"
set logscale y
plot "< awk -F, 'NR > 1 && $1 == \"walk\"' '" . loss . "'" using ($3 + 0.01):xtic(stringcolumn(2) . " " . stringcolumn(13)) title "error at the end (mm)", \
     '' using ($5 + 0.01) title "sigma at the end (mm)", \
     '' using ($7 + 0.01) title "largest step after return (mm)", \
     '' using ($9 + 0.01) title "RMS at 20 ms (mm)"

# 4. Error against cost: position RMS at 20 ms per scene against CPU per second of tracking.
unset style
set style data points
set xtics norotate
set output dir . "/tracking6_error_cost.png"
set title "Position RMS at 20 ms against CPU per second of tracking (1 kHz IMU + the scene's light)"
set logscale xy
set xlabel "CPU us per second of tracking"
set ylabel "RMS |p - truth| at 20 ms (mm)"
plot for [m in "track6 track6-ekf"] for [sc in scenes] "< awk -F, 'NR > 1 && $1 == \"" . m . "\" && $2 == \"" . sc . "\"' '" . ecost . "'" using 3:4 with points pt 7 ps 1.5 title m . " " . sc
