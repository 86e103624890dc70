# Charts for hmd-bench predict (tools/lib/bench_predict.c).
# Usage: gnuplot -e "dir='build/bench'" tools/charts/predict.gp
# Reads DIR/predict.csv, DIR/predict_sweep.csv, DIR/fusion.csv; writes
#   DIR/predict_pareto.png   error against cost (update + predict ns), one
#                            point per fusion x predictor pair, at 20 and
#                            100 ms, mean and p99, on the Index recording
#                            (the fast synthetic turn when it is absent)
#   DIR/predict_horizon.png  mean error against horizon (10-100 ms; at 0 ms
#                            every method is exact), one line per predictor
#                            with the default fusion (eskf), on four scenes
#   DIR/predict_noise.png    mean error at 20 and 100 ms against noise level
#   DIR/predict_drop.png     mean error at 20 and 100 ms against the share of dropped
#                            samples (both on look-around; where each fails)
#   DIR/fusion_inclination.png  inclination error RMS per scene and fusion,
#                            with VQF's when the bench ran it
#   DIR/predict_cost.png     the cost split, eskf fusion, one group per
#                            predictor: fusion update, predictor update
#                            (each timed alone), predict call, ns
# predict.csv columns: 1 fusion, 2 predictor, 3 scene, 4 horizon_ms,
# 5 mean, 6 p50, 7 p99, 8 max, 9 rms (deg), 10 jitter, 11 update_ns (fusion
# + predictor update, run together), 12 predict_ns, 13 fusion_update_ns,
# 14 predictor_update_ns.
# Rows are picked with awk (a Debian base tool) so each line joins only the
# points of one method.

if (!exists("dir")) dir = "build/bench"
pred = dir . "/predict.csv"
sweep = dir . "/predict_sweep.csv"
fus = dir . "/fusion.csv"

set terminal pngcairo size 1200,800 noenhanced font ",10"
set datafile separator ","
set grid

fusions = "gyro complementary mahony madgwick eskf"
predictors = "hold const-vel const-acc speed-scaled des kalman adaptive"

has_index = system(sprintf("grep -q ',real-index-yank,' '%s' && echo 1 || echo 0", pred)) + 0
fast = has_index ? "real-index-yank" : "fast-turn"

# predict.csv: fusion F, scene S, horizon H (any predictor), sorted by predictor.
selp(f, s, h) = sprintf("< awk -F, 'NR > 1 && $1 == \"%s\" && $3 == \"%s\" && $4 == %s' '%s'", f, s, h, pred)
# predict.csv: fusion F, predictor P, scene S, sorted by horizon.
selh(f, p, s) = sprintf("< awk -F, 'NR > 1 && $4 > 0 && $1 == \"%s\" && $2 == \"%s\" && $3 == \"%s\"' '%s' | sort -t, -g -k4", f, p, s, pred)
# predict_sweep.csv: fusion F, predictor P, sweep K, horizon H, sorted by level.
sels(f, p, k, h) = sprintf("< awk -F, 'NR > 1 && $1 == \"%s\" && $2 == \"%s\" && $3 == \"%s\" && $5 == %s' '%s' | sort -t, -g -k4", f, p, k, h, sweep)

# 1. Pareto: error against cost.
set output dir . "/predict_pareto.png"
set multiplot layout 2,2 title "Prediction error against cost per sample on " . fast . " (labels: predictor)"
set logscale y
set xlabel "update + predict ns (fusion + predictor update, one predict call)"
set key top right
do for [h in "20 100"] {
    do for [c in "5 7"] {
        set title sprintf("%s ms ahead: %s", h, c eq "5" ? "mean" : "p99")
        set ylabel (c eq "5" ? "mean error (deg)" : "p99 error (deg)")
        plot for [i=1:words(fusions)] selp(word(fusions, i), fast, h) using ($11 + $12):(column(c + 0)) with points pt 7 ps 1.2 lc i title word(fusions, i), \
             for [i=1:words(fusions)] selp(word(fusions, i), fast, h) using ($11 + $12):(column(c + 0)):2 with labels offset 0,0.7 font ",7" tc lt i notitle
    }
}
unset multiplot

# 2. Error against horizon, default fusion.
set output dir . "/predict_horizon.png"
set multiplot layout 2,2 title "Mean prediction error against horizon, eskf fusion, one line per predictor"
set xlabel "horizon (ms)"
set ylabel "mean error (deg)"
set key top left
set logscale y
do for [s in fast . " look-around shake turn-300"] {
    set title s
    plot for [i=1:words(predictors)] selh("eskf", word(predictors, i), s) using 4:5 with linespoints lw 2 lc i title word(predictors, i)
}
unset multiplot

# 3. and 4. Where each method fails: noise and drops, on look-around.
do for [k in "noise drop"] {
    set output dir . "/predict_" . k . ".png"
    set multiplot layout 1,2 title sprintf("Mean prediction error on look-around against %s (solid 20 ms ahead, dashed 100 ms)", k eq "noise" ? "the noise level (x the synthesiser's 0.005 rad/s, 0.02 m/s^2)" : "the share of samples dropped (%)")
    set xlabel (k eq "noise" ? "noise (x)" : "dropped (%)")
    set ylabel "mean error (deg)"
    if (k eq "noise") { set logscale x } else { unset logscale x }
    set title "eskf fusion, each predictor"
    plot for [i=1:words(predictors)] sels("eskf", word(predictors, i), k, "20") using 4:6 with linespoints lw 2 lc i title word(predictors, i), \
         for [i=1:words(predictors)] sels("eskf", word(predictors, i), k, "100") using 4:6 with linespoints lw 1 dt 2 lc i notitle
    set title "adaptive predictor, each fusion"
    plot for [i=1:words(fusions)] sels(word(fusions, i), "adaptive", k, "20") using 4:6 with linespoints lw 2 lc i title word(fusions, i), \
         for [i=1:words(fusions)] sels(word(fusions, i), "adaptive", k, "100") using 4:6 with linespoints lw 1 dt 2 lc i notitle
    unset multiplot
}
unset logscale x

# 5. Inclination: fused against true gravity direction, per scene.
set output dir . "/fusion_inclination.png"
set title "Inclination error (angle between fused and true gravity in the headset frame), RMS"
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set xtics rotate by -30
set ylabel "deg RMS"
set xlabel ""
set logscale y
set key top left
methods = fusions . " vqf"
scenes = system(sprintf("awk -F, 'NR > 1 && $3 != \"\" {print $2}' '%s' | awk '!seen[$0]++' | tr '\\n' ' '", fus))
# One table row per scene, one column per method (empty where missing).
tab = sprintf("< awk -F, 'NR > 1 && $3 != \"\" { v[$2 \",\" $1] = $3; if (!($2 in s)) { s[$2] = 1; o[++n] = $2 } } END { nm = split(\"%s\", m, \" \"); for (i = 1; i <= n; i++) { line = o[i]; for (j = 1; j <= nm; j++) line = line \",\" ((o[i] \",\" m[j]) in v ? v[o[i] \",\" m[j]] : \"\"); print line } }' '%s'", methods, fus)
plot for [j=1:words(methods)] tab using (column(j + 1)):xtic(1) title word(methods, j)

# 6. The cost split of each predictor with the default fusion, on the same
# scene as the Pareto chart (one row per pair: the 20 ms one).
set output dir . "/predict_cost.png"
set title "Cost per sample and per call, eskf fusion, on " . fast . " (min of the bench's passes)"
set ylabel "ns"
unset logscale y
set key top left
cost = sprintf("< awk -F, 'NR > 1 && $1 == \"eskf\" && $3 == \"%s\" && $4 == 20' '%s'", fast, pred)
plot cost using 13:xtic(2) title "fusion update", \
     cost using 14 title "predictor update", \
     cost using 12 title "predict call"
