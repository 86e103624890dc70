# Charts for hmd-bench lighthouse (tools/lib/bench_lighthouse.c).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/lighthouse.gp
# Reads DIR/lighthouse_{synth,wire,real}.csv, writes DIR/lighthouse_*.png.
# Rows are picked with awk so each line joins the points of one series.

if (!exists("dir")) dir = "build/bench"
synth = dir . "/lighthouse_synth.csv"
real = dir . "/lighthouse_real.csv"

set terminal pngcairo size 1100,640 noenhanced font ",11"
set datafile separator ","
set key outside right top
set grid
set logscale y

cals = "nominal phase tilt curve all"
solvers = "lm gn linear lm+rate"
scenes = "still slow-walk fast-turn one-hidden half-occluded reflections neck-turn"

# rows of generation G, solver S, calibration C, in scene order (column 14 = scene index)
sel(g, s, c) = sprintf("< awk -F, 'BEGIN{split(\"%s\", sc, \" \"); for (i in sc) ix[sc[i]] = i - 1} NR > 1 && $1 == %d && $3 == \"%s\" && $4 == \"%s\" && $7 != \"inf\" {print $0 \",\" ix[$2]}' '%s'", scenes, g, s, c, synth)

# 1. What each calibration term buys: RMS position error per scene, LM solver.
set output dir . "/lighthouse_cal.png"
set multiplot layout 1,2 title "Position error (RMS, mm) per scene and calibration terms told to the solver (LM solver)"
set xlabel "scene"
set ylabel "RMS |p - truth| (mm)"
set xtics ("still" 0, "walk" 1, "turn" 2, "1 station" 3, "half occl." 4, "reflect." 5, "neck" 6)
set title "Lighthouse 1.0"
plot for [c in cals] sel(1, "lm", c) using 14:7 with linespoints lw 2 title c
set title "Lighthouse 2.0"
plot for [c in cals] sel(2, "lm", c) using 14:7 with linespoints lw 2 title c
unset multiplot

# 1b. What fitting a station's terms buys when no OOTX comes (LH1,
# lh_bundle_fit_cal on windows): the headset's path error and one fit's time.
fit = dir . "/lighthouse_fit.csv"
fsel(t) = sprintf("< awk -F, 'NR > 1 && $2 == \"%s\"' '%s'", t, fit)
set output dir . "/lighthouse_fit.png"
set multiplot layout 1,2 title "A station without OOTX, its terms fitted from 12 windows (hmd-synth's station 0 terms)"
unset logscale y
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set xtics auto
set xlabel ""
set yrange [0:*]
set title "path error against the truth (mm)"
set ylabel "mm"
plot for [t in "nominal phase tilt phase+tilt"] fsel(t) using 5:xtic(1) title t
set title "one fit (us)"
set ylabel "us"
plot for [t in "nominal phase tilt phase+tilt"] fsel(t) using 9:xtic(1) title t
unset multiplot
unset style data
set style data points
set autoscale y
set logscale y

# 2. What each solver buys: error against time per solve, full calibration.
set output dir . "/lighthouse_solvers.png"
set multiplot layout 1,2 title "p99 position error against wall time per solve, every scene (full calibration; LH1 left, LH2 right)"
set xlabel "us per solve"
set ylabel "p99 |p - truth| (mm)"
set logscale x
set xtics auto
set title "Lighthouse 1.0"
plot for [s in solvers] sel(1, s, "all") using 12:8 with points pointsize 1.6 title s
set title "Lighthouse 2.0"
plot for [s in solvers] sel(2, s, "all") using 12:8 with points pointsize 1.6 title s
unset multiplot
unset logscale x

# 3. On the wire: hmd-synth --light captures through the whole device, against their truth.
wire = dir . "/lighthouse_wire.csv"
set output dir . "/lighthouse_wire.png"
set title "hmd-synth --light through the device: position error RMS / p99 (mm) per motion profile, without and with reflections"
unset logscale y
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set xlabel ""
set ylabel "mm"
set xtics auto
set yrange [0:*]
plot wire every ::1 using 5:xtic(stringcolumn(1) . (int(column(2)) ? " +refl" : "")) title "RMS", '' every ::1 using 6 title "p99"

# 4. The real captures: still jitter (pose_jitter.py) and first light to first pose.
# Drawn only when a capture was there to replay (CAPTURES may be absent).
nreal = int(system(sprintf("awk -F, 'NR > 1' '%s' | wc -l", real)))
if (nreal > 0) {
    set output dir . "/lighthouse_real.png"
    set title "Real captures: still jitter RMS / p99 (mm, pose_jitter.py; blank where it finds no still window) and first light to first pose (s)"
    set ylabel "mm / s"
    plot real every ::1 using 5:xtic(1) title "jitter RMS mm", '' every ::1 using 6 title "jitter p99 mm", \
         '' every ::1 using 4 title "first pose s"
}
