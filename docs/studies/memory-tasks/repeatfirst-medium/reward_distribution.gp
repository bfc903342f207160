set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'reward_distribution.png'
set xlabel 'evaluation reward'
set ylabel 'episodes'
set style fill transparent solid 0.4
set title 'Evaluation rewards, pooled over seeds'
plot 'rewards_carried.dat' using 1:2:(10) with boxes lc 1 title 'carried', 'rewards_window.dat' using 1:2:(10) with boxes lc 2 title 'window', 'rewards_model3.dat' using 1:2:(10) with boxes lc 3 title 'model3', 'rewards_framestack.dat' using 1:2:(10) with boxes lc 4 title 'framestack', 'rewards_window-1.dat' using 1:2:(10) with boxes lc 5 title 'window-1', 'rewards_window-2.dat' using 1:2:(10) with boxes lc 6 title 'window-2', 'rewards_window-4.dat' using 1:2:(10) with boxes lc 7 title 'window-4', 'rewards_window-16.dat' using 1:2:(10) with boxes lc 8 title 'window-16', 'rewards_window-32.dat' using 1:2:(10) with boxes lc 9 title 'window-32'
