/* bench_step: placeholder. */
int main(void)
{
    return 0;
}
