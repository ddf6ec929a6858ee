# Package marker: the OpenCL sources here ship as package data of phongcl.kernels.
