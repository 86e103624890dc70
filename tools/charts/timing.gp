# Charts for hmd-bench timing (tools/lib/bench_timing.c).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/timing.gp
# Reads DIR/timing_{clock,vsync,pacer}.csv, writes DIR/timing_*.png.
# Rows are picked with awk (a Debian base tool) so each line joins only the
# points of one sweep.

if (!exists("dir")) dir = "build/bench"
clock = dir . "/timing_clock.csv"
vsync = dir . "/timing_vsync.csv"
pacer = dir . "/timing_pacer.csv"

set terminal pngcairo size 1000,640 noenhanced font ",11"
set datafile separator ","
set key outside right top
set grid
set logscale y

methods = "last window_min envelope_fit kalman"
estimators = "last_nominal fit pll"

# awk filter: rows of method/estimator M (column 1) where the named columns
# hold the given values; sorted by the swept column.
sel(file, m, cond, sortcol) = sprintf("< awk -F, 'NR > 1 && $1 == \"%s\" && %s' '%s' | sort -t, -g -k%d", m, cond, file, sortcol)

# 1. Clock: p99 error against update cost, every sweep point.
set output dir . "/timing_clock_cost.png"
set title "Clock mapping: p99 error vs cost per sample (all jitter/drop/drift runs)"
set xlabel "ns per update"
set ylabel "p99 |mapped - true| (us)"
set logscale x
plot for [m in methods] sel(clock, m, "1", 11) using 11:9 with points pointsize 1.3 title m
unset logscale x

# 2. Clock: p99 error against USB jitter (drop 1 %), drift 0 and 100 ppm.
set output dir . "/timing_clock_jitter.png"
set title "Clock mapping: p99 error vs USB jitter (1 % drops; solid 100 ppm, dashed 0 ppm)"
set xlabel "mean USB delay above the floor (us)"
set logscale x
plot for [i=1:words(methods)] sel(clock, word(methods, i), "$3 == 1 && $4 == 100", 2) using 2:9 with linespoints lt i lw 2 title word(methods, i) . " 100 ppm", \
     for [i=1:words(methods)] sel(clock, word(methods, i), "$3 == 1 && $4 == 0", 2) using 2:9 with linespoints lt i dt 2 title word(methods, i) . " 0 ppm"
unset logscale x

# 3. Clock: p99 error against drop rate (1 ms jitter, 100 ppm).
set output dir . "/timing_clock_drop.png"
set title "Clock mapping: p99 error vs report drop rate (1 ms jitter, 100 ppm)"
set xlabel "reports dropped (%)"
plot for [i=1:words(methods)] sel(clock, word(methods, i), "$2 == 1000 && $4 == 100", 3) using 3:9 with linespoints lt i lw 2 title word(methods, i)

# 4. Vsync: p99 prediction error against jitter, 1 and 90 frames ahead.
set output dir . "/timing_vsync_jitter.png"
set title "Next-vsync prediction: p99 error vs USB jitter (1 % drops, 100 ppm; solid 90 frames = 1 s ahead, dashed 1 frame)"
set xlabel "mean USB delay above the floor (us)"
set ylabel "p99 |predicted - true vsync| (us)"
set logscale x
plot for [i=1:words(estimators)] sel(vsync, word(estimators, i), "$3 == 1 && $4 == 100 && $5 == 90", 2) using 2:11 with linespoints lt i lw 2 title word(estimators, i) . " +90", \
     for [i=1:words(estimators)] sel(vsync, word(estimators, i), "$3 == 1 && $4 == 100 && $5 == 1", 2) using 2:11 with linespoints lt i dt 2 title word(estimators, i) . " +1"
unset logscale x

# 5. Vsync: p99 prediction error against drop rate and against drift.
set output dir . "/timing_vsync_drop.png"
set title "Next-vsync prediction, 90 frames ahead: p99 error vs drop rate (1 ms jitter; solid 100 ppm, dashed 0 ppm)"
set xlabel "reports dropped (%)"
plot for [i=1:words(estimators)] sel(vsync, word(estimators, i), "$2 == 1000 && $4 == 100 && $5 == 90", 3) using 3:11 with linespoints lt i lw 2 title word(estimators, i) . " 100 ppm", \
     for [i=1:words(estimators)] sel(vsync, word(estimators, i), "$2 == 1000 && $4 == 0 && $5 == 90", 3) using 3:11 with linespoints lt i dt 2 title word(estimators, i) . " 0 ppm"

# 6. Vsync: error against cost.
set output dir . "/timing_vsync_cost.png"
set title "Next-vsync prediction (90 frames ahead): p99 error vs cost per vsync (all runs)"
set xlabel "ns per update"
plot for [e in estimators] sel(vsync, e, "$5 == 90", 13) using 13:11 with points pointsize 1.3 title e

# 7. Pacer: wake lateness on this machine.
set output dir . "/timing_pacer.png"
set title "Pacer wake lateness on this machine (500 wakes on an 11.1 ms grid)"
set xlabel ""
set ylabel "lateness (us)"
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set xtics nomirror
set logscale y
set yrange [0.1:*]
plot pacer using 4:xtic(1) title "p50", '' using 5 title "p90", '' using 6 title "p99", '' using 7 title "max"
