set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'learning_curves.png'
set xlabel 'env steps'
set ylabel 'reward (20-episode moving average)'
set key top left
set title 'Learning curves: mean and min-max band over seeds'
plot 'curve_switching.dat' using 1:3:4 with filledcurves lc 1 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 1 title 'switching', 'curve_fixed-bi.dat' using 1:3:4 with filledcurves lc 2 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 2 title 'fixed-bi', 'curve_fixed-uni.dat' using 1:3:4 with filledcurves lc 3 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 3 title 'fixed-uni', 'curve_dual.dat' using 1:3:4 with filledcurves lc 4 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 4 title 'dual', 'curve_threshold0.dat' using 1:3:4 with filledcurves lc 5 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 5 title 'threshold0', 'curve_episodes20.dat' using 1:3:4 with filledcurves lc 6 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 6 title 'episodes20', 'curve_every5.dat' using 1:3:4 with filledcurves lc 7 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 7 title 'every5'
