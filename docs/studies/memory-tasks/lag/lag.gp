set terminal pngcairo noenhanced size 1500,500 font ',10'
set output 'lag.png'
set multiplot layout 1,3 title 'How far back the decisions look: cumulative share of the policy saliency by lag, per run'
set logscale x
set xlabel 'lag + 1 (1: the newest observation)'
set ylabel 'share of the saliency within the lag'
set yrange [0:1.02]
set grid
set arrow from 8, graph 0 to 8, graph 1 nohead dashtype 2 lc rgb 'gray40'
set key bottom right
set title 'RepeatFirst Medium'
plot for [i=0:9] 'repeatfirst-medium_carried.dat' index i with lines lw 0.6 lc 1 notitle, 'repeatfirst-medium_carried.dat' index 10 with lines lw 3 lc 1 title 'carried (mean of 10)', for [i=0:9] 'repeatfirst-medium_window.dat' index i with lines lw 0.6 lc 2 notitle, 'repeatfirst-medium_window.dat' index 10 with lines lw 3 lc 2 title 'window (mean of 10)'
set title 'CountRecall Easy'
plot for [i=0:9] 'countrecall-easy_carried.dat' index i with lines lw 0.6 lc 1 notitle, 'countrecall-easy_carried.dat' index 10 with lines lw 3 lc 1 title 'carried (mean of 10)', for [i=0:9] 'countrecall-easy_window.dat' index i with lines lw 0.6 lc 2 notitle, 'countrecall-easy_window.dat' index 10 with lines lw 3 lc 2 title 'window (mean of 10)'
set title 'CartPole-v1, velocities masked'
plot for [i=0:9] 'cartpole-masked_carried.dat' index i with lines lw 0.6 lc 1 notitle, 'cartpole-masked_carried.dat' index 10 with lines lw 3 lc 1 title 'carried (mean of 10)', for [i=0:9] 'cartpole-masked_window.dat' index i with lines lw 0.6 lc 2 notitle, 'cartpole-masked_window.dat' index 10 with lines lw 3 lc 2 title 'window (mean of 10)'
unset multiplot
