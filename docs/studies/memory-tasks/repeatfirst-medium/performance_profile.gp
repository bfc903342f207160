set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'performance_profile.png'
set xlabel 'mean evaluation reward of a run (tau)'
set ylabel 'share of seeds above tau'
set yrange [0:1.05]
set key below
set title 'Performance profile over seeds, with pointwise 95% bootstrap bands'
plot 'profile_carried.dat' using 1:3:4 with filledcurves lc 1 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 1 title 'carried', 'profile_window.dat' using 1:3:4 with filledcurves lc 2 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 2 title 'window', 'profile_model3.dat' using 1:3:4 with filledcurves lc 3 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 3 title 'model3', 'profile_framestack.dat' using 1:3:4 with filledcurves lc 4 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 4 title 'framestack', 'profile_window-1.dat' using 1:3:4 with filledcurves lc 5 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 5 title 'window-1', 'profile_window-2.dat' using 1:3:4 with filledcurves lc 6 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 6 title 'window-2', 'profile_window-4.dat' using 1:3:4 with filledcurves lc 7 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 7 title 'window-4', 'profile_window-16.dat' using 1:3:4 with filledcurves lc 8 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 8 title 'window-16', 'profile_window-32.dat' using 1:3:4 with filledcurves lc 9 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 9 title 'window-32'
