# Chart for hmd-bench openxr (layer/openxr/bench_openxr.sh, which runs it when
# gnuplot is installed). Usage: gnuplot -e "dir='build/bench'" tools/charts/openxr.gp
# Reads DIR/openxr.csv, writes DIR/openxr.png: app frames/s and composited/s
# per run (copy / distortion pass at each render scale), xrEndFrame p99 beside.

if (!exists("dir")) dir = "build/bench"
csv = dir . "/openxr.csv"
set terminal pngcairo size 1000,560 noenhanced font ",11"
set output dir . "/openxr.png"
set datafile separator ","
set title "hello_xr on libhmd (lavapipe): app frames/s and composited/s per run"
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set boxwidth 0.9
set grid y
set key outside right top
set ylabel "frames / s"
set y2label "xrEndFrame p99 (ms)"
set y2tics
set ytics nomirror
set xtics rotate by -20
# columns: 1 mode, 2 render_scale, 3 eye, 9 submitted_per_s, 10 composited_per_s, 12 endframe_p99_ms
plot csv every ::1 using 9:xtic(sprintf("%s %s", strcol(1), strcol(3))) title "app frames/s", \
     '' every ::1 using 10 title "composited/s", \
     '' every ::1 using 0:12 axes x1y2 with linespoints lw 2 pt 7 title "xrEndFrame p99 (ms)"
