name: [x
duration_s: : 3
	- y
