# Charts for the BROAD trials of hmd-bench predict (tools/lib/bench_broad.c).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/broad.gp
# Reads DIR/broad.csv (fusion,trial,incl_rms_deg,incl_p99_deg,update_ns,
# incl_mean_deg,incl_max_deg); writes
#   DIR/broad_inclination.png  inclination error against optical truth over
#                              each trial's moving samples, per fusion method
#                              and VQF: RMS (bars) and the worst sample (max)
#   DIR/broad_cost.png         fusion_update's ns per sample per trial (VQF:
#                              its compiled batch update seen from python)
# Without broad.csv (no CAPTURES/broad) it says so and draws nothing.

if (!exists("dir")) dir = "build/bench"
csv = dir . "/broad.csv"
if (system(sprintf("test -s '%s' && echo 1 || echo 0", csv)) + 0 == 0) {
    print csv . " not found: no BROAD charts (the trials were skipped)"
    exit
}

set terminal pngcairo size 1200,900 noenhanced font ",10"
set datafile separator ","
set grid ytics
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set xlabel "BROAD trial (CAPTURES/broad: 11, 12 slow translation; 16 fast translation, accelerometer past 4 g; 24 tapping)"
set key outside right top
methods = "gyro complementary mahony madgwick eskf vqf"
# One table row per trial, one column per method, from column `c`.
table(c) = sprintf("< awk -F, -v c=%d 'NR > 1 { v[$2 \",\" $1] = $c; if (!($2 in s)) { s[$2] = 1; o[++n] = $2 } } END { nm = split(\"%s\", m, \" \"); for (i = 1; i <= n; i++) { line = o[i]; for (j = 1; j <= nm; j++) line = line \",\" ((o[i] \",\" m[j]) in v ? v[o[i] \",\" m[j]] : \"\"); print line } }' '%s'", c, methods, csv)

set output dir . "/broad_inclination.png"
set multiplot layout 2,1
set title "Inclination error against optical truth, RMS over the moving samples"
set ylabel "deg RMS"
set logscale y
plot for [j=1:words(methods)] table(3) using (column(j + 1)):xtic(1) title word(methods, j)
set title "Worst sample"
set ylabel "deg"
plot for [j=1:words(methods)] table(7) using (column(j + 1)):xtic(1) title word(methods, j)
unset multiplot

set output dir . "/broad_cost.png"
set title "Cost per update (min of the bench's passes; compare within one run only)"
set ylabel "ns per sample"
set logscale y
plot for [j=1:words(methods)] table(5) using (column(j + 1)):xtic(1) title word(methods, j)
