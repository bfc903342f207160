set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'performance_profile.png'
set xlabel 'mean evaluation reward of a run (tau)'
set ylabel 'share of seeds above tau'
set yrange [0:1.05]
set key below
set title 'Performance profile over seeds, with pointwise 95% bootstrap bands'
plot 'profile_carried-tuned.dat' using 1:3:4 with filledcurves lc 1 fs transparent solid 0.2 notitle, '' using 1:2 with lines lw 2 lc 1 title 'carried-tuned'
