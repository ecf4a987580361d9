module xsq

go 1.19
