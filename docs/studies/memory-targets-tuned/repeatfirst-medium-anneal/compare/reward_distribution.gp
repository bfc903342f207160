set terminal pngcairo noenhanced size 900,540 font ',10'
set output 'reward_distribution.png'
set xlabel 'evaluation reward'
set ylabel 'episodes'
set style fill transparent solid 0.4
set title 'Evaluation rewards, pooled over seeds'
plot 'rewards_carried-tuned.dat' using 1:2:(10) with boxes lc 1 title 'carried-tuned'
