set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'learning_curves.png'
set xlabel 'env steps'
set ylabel 'reward (20-episode moving average)'
set key below
set title 'Learning curves: mean and min-max band over seeds'
plot 'curve_carried-tuned.dat' using 1:3:4 with filledcurves lc 1 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 1 title 'carried-tuned'
