# Charts and pictures for `hmd-bench optics`.
# Usage: gnuplot -e "dir='build/bench'" tools/charts/optics.gp
# Reads DIR/optics_warp_chart_HS.dat and the optics_*_HS.dat outlines
# (hmd-bench optics writes them beside its CSVs); writes PNGs there.
if (!exists("dir")) dir = "build/bench"
set terminal pngcairo size 1000,700 font ",11"

# Warp error against vertex count (bare grid, all channels pooled).
set output dir."/optics_warp_error.png"
set title "Warp error against vertex count (grids 8..128, red+green+blue)"
set xlabel "vertices (bare N x N grid)"
set ylabel "warp error, panel pixels"
set logscale xy
set grid
set key top right
set arrow 1 from graph 0, first 0.5 to graph 1, first 0.5 nohead dt 2 lc rgb "gray40"
set label 1 "0.5 px target" at graph 0.02, first 0.58 tc rgb "gray40"
set datafile separator whitespace
w(hs) = dir."/optics_warp_chart_".hs.".dat"
plot w("vive")  using 2:5 with linespoints lw 2 pt 7 lc rgb "#c0392b" title "Vive max", \
     w("vive")  using 2:4 with linespoints dt 2 pt 6 lc rgb "#c0392b" title "Vive p99", \
     w("vive")  using 2:3 with linespoints dt 3 pt 4 lc rgb "#c0392b" title "Vive p50", \
     w("vive")  using 6:7 with linespoints lw 1 pt 2 lc rgb "#e59866" title "Vive max, culled mesh", \
     w("index") using 2:5 with linespoints lw 2 pt 7 lc rgb "#2471a3" title "Index max", \
     w("index") using 2:4 with linespoints dt 2 pt 6 lc rgb "#2471a3" title "Index p99", \
     w("index") using 2:3 with linespoints dt 3 pt 4 lc rgb "#2471a3" title "Index p50", \
     w("index") using 6:7 with linespoints lw 1 pt 2 lc rgb "#85c1e9" title "Index max, culled mesh"
unset arrow 1
unset label 1
unset logscale

# Pictures: hidden-area mesh over the render target, warp mesh over the panel.
set datafile separator whitespace
set size ratio -1
set yrange [1:0]
set xrange [0:1]
unset grid
set key off
do for [hs in "vive index"] {
    set terminal pngcairo size 800,880 font ",11"
    set output dir."/optics_hidden_".hs.".png"
    set title "Hidden-area mesh, ".hs." left eye (render-target UV, v down)"
    set xlabel "u"
    set ylabel "v"
    plot dir."/optics_hidden_".hs.".dat" using 1:2 with filledcurves closed fs solid 0.35 lc rgb "#444444", \
         ""                               using 1:2 with lines lw 0.6 lc rgb "#000000", \
         dir."/optics_boundary_".hs.".dat" using 1:2 with linespoints pt 7 ps 0.4 lw 1.5 lc rgb "#c0392b"
    set output dir."/optics_warp_".hs.".png"
    set title "Warp mesh, ".hs." left eye, after culling (panel UV, v down)"
    plot dir."/optics_warp_".hs.".dat" using 1:2 with lines lw 0.3 lc rgb "#2471a3"
}
