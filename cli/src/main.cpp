#include <cstdio>
int main() { std::puts("rheovane: under construction"); return 1; }
