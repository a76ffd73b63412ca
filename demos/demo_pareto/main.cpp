// Placeholder: replaced by the demo.
int main() { return 1; }
